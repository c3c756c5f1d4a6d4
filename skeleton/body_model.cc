#include "skeleton/body_model.h"

#include <algorithm>
#include <vector>

#include <glm/geometric.hpp>

#include "skeleton/anthropometry.h"
#include "skeleton/frames.h"

namespace vid2rig::body {
namespace a = anthropometry;

std::array<glm::vec3, kJointCount> StandardRestPositions(double height_m) {
  const auto p = [height_m](double x, double y, double z = 0) {
    return glm::vec3(x * height_m, y * height_m, z * height_m);
  };
  const double shoulder_x = a::kShoulderHalfWidth;
  const double elbow_x = shoulder_x + a::kUpperArm;
  const double wrist_x = elbow_x + a::kForearm;
  const double hip_x = a::kHipWidth / 2;
  std::array<glm::vec3, kJointCount> joint_in_world_m;
  joint_in_world_m[kAbdomen] = p(0, a::kAbdomen);
  joint_in_world_m[kChest] = p(0, a::kChest);
  joint_in_world_m[kNeck] = p(0, a::kNeck);
  joint_in_world_m[kHead] = p(0, a::kHeadCentre);
  joint_in_world_m[kLeftShoulder] = p(shoulder_x, a::kShoulder);
  joint_in_world_m[kLeftElbow] = p(elbow_x, a::kShoulder);
  joint_in_world_m[kLeftWrist] = p(wrist_x, a::kShoulder);
  joint_in_world_m[kRightShoulder] = p(-shoulder_x, a::kShoulder);
  joint_in_world_m[kRightElbow] = p(-elbow_x, a::kShoulder);
  joint_in_world_m[kRightWrist] = p(-wrist_x, a::kShoulder);
  joint_in_world_m[kLeftHip] = p(hip_x, a::kHip);
  joint_in_world_m[kLeftKnee] = p(hip_x, a::kKnee);
  joint_in_world_m[kLeftAnkle] = p(hip_x, a::kAnkle);
  joint_in_world_m[kRightHip] = p(-hip_x, a::kHip);
  joint_in_world_m[kRightKnee] = p(-hip_x, a::kKnee);
  joint_in_world_m[kRightAnkle] = p(-hip_x, a::kAnkle);
  return joint_in_world_m;
}

namespace {

// End Sites in each leaf joint's frame for a subject of height H: head top, hand tip, toe.
void AddEndSites(double height_m, Skeleton* s) {
  const float h = static_cast<float>(height_m);
  s->end_sites_m[kHead] = glm::vec3(0, (a::kHeadTop - a::kHeadCentre) * h, 0);
  s->end_sites_m[kLeftWrist] = glm::vec3(a::kHand * h, 0, 0);
  s->end_sites_m[kRightWrist] = glm::vec3(-a::kHand * h, 0, 0);
  const glm::vec3 toe(0, -a::kAnkle * h, (a::kFootLength - 0.25 * a::kFootLength) * h);
  s->end_sites_m[kLeftAnkle] = toe;
  s->end_sites_m[kRightAnkle] = toe;
}

Skeleton EmptyBodySkeleton() {
  Skeleton s;
  for (int j = 0; j < kJointCount; ++j) {
    s.names.emplace_back(kNodeNames[j]);
    s.parents.push_back(kParents[j]);
  }
  s.rest_offsets_m.resize(kJointCount);
  s.end_sites_m.resize(kJointCount);
  return s;
}

}  // namespace

Skeleton StandardSkeleton(double height_m) {
  const auto joint_in_world_m = StandardRestPositions(height_m);
  Skeleton s = EmptyBodySkeleton();
  for (int j = 0; j < kJointCount; ++j) {
    const int parent = kParents[j];
    s.rest_offsets_m[j] = joint_in_world_m[j] - (parent < 0 ? glm::vec3(0) : joint_in_world_m[parent]);
  }
  AddEndSites(height_m, &s);
  return s;
}

namespace {

double Median(std::vector<double>* values) {
  if (values->empty()) return 0;
  std::nth_element(values->begin(), values->begin() + values->size() / 2, values->end());
  return (*values)[values->size() / 2];
}

// Children of the torso joints, placed in the torso frame rather than along a fixed T-pose direction.
bool IsTorsoChild(int joint) { return kParents[joint] == kAbdomen || kParents[joint] == kChest; }

}  // namespace

Skeleton FitSkeleton(std::span<const glm::vec3> joints_in_world_m, double height_m) {
  Skeleton s = StandardSkeleton(height_m);
  const size_t frames = joints_in_world_m.size() / kJointCount;
  if (frames == 0) return s;
  std::vector<double> samples[3];
  for (int j = 0; j < kJointCount; ++j) {
    for (auto& axis : samples) axis.clear();
    for (size_t f = 0; f < frames; ++f) {
      const glm::vec3* p = &joints_in_world_m[f * kJointCount];
      if (j == kAbdomen) {
        samples[1].push_back(p[kAbdomen].y);
        continue;
      }
      const int parent = kParents[j];
      if (!IsTorsoChild(j)) {
        samples[0].push_back(glm::distance(p[j], p[parent]));
        continue;
      }
      glm::mat3 world_from_torso;
      const bool ok = parent == kAbdomen
                          ? TorsoFrame(p[kChest] - p[kAbdomen], p[kLeftHip] - p[kRightHip], &world_from_torso)
                          : TorsoFrame(p[kNeck] - p[kChest], p[kLeftShoulder] - p[kRightShoulder], &world_from_torso);
      if (!ok) continue;
      const glm::vec3 offset_in_torso = glm::transpose(world_from_torso) * (p[j] - p[parent]);
      for (int axis = 0; axis < 3; ++axis) samples[axis].push_back(offset_in_torso[axis]);
    }
    if (j == kAbdomen) {
      s.rest_offsets_m[j] = glm::vec3(0, Median(&samples[1]), 0);
    } else if (!IsTorsoChild(j)) {
      s.rest_offsets_m[j] = glm::normalize(s.rest_offsets_m[j]) * static_cast<float>(Median(&samples[0]));
    } else if (!samples[0].empty()) {
      s.rest_offsets_m[j] = glm::vec3(Median(&samples[0]), Median(&samples[1]), Median(&samples[2]));
    }
  }
  return s;
}

bool IsBodyModel(const Skeleton& skeleton) {
  if (skeleton.JointCount() != kJointCount) return false;
  for (int j = 0; j < kJointCount; ++j) {
    if (skeleton.names[j] != kNodeNames[j] || skeleton.parents[j] != kParents[j]) return false;
  }
  return true;
}

}  // namespace vid2rig::body
