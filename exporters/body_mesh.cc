#include "exporters/body_mesh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <span>

#include <glm/geometric.hpp>

namespace vid2rig {
namespace {

constexpr float kMinBoneLengthM = 1e-6f;
constexpr float kThicknessPerLength = 0.3f;  // thickness / bone length before clamping
constexpr float kMinThicknessM = 0.02f;      // for a 1.75 m person
constexpr float kMaxThicknessM = 0.08f;
constexpr float kReferenceSizeM = 1.75f;
constexpr float kTipRatio = 0.7f;            // the far end is narrower, so the bone's direction shows
constexpr int kSides = 8;

struct Bone {
  glm::vec3 from_m;
  glm::vec3 to_m;
  int joint;  // the joint moving the bone: the one at `from_m`
};

// Height of the rest pose (joints and End Sites): its Y extent, which for a person does not depend on
// the arms' pose, or its largest extent when the figure is not upright; 1.75 m when it is a point.
float RestSizeM(const Skeleton& skeleton) {
  const glm::vec3 extent = RestExtentM(skeleton);
  const float largest = std::max({extent.x, extent.y, extent.z});
  const float size = extent.y >= 0.25f * largest ? extent.y : largest;
  return size > kMinBoneLengthM ? size : kReferenceSizeM;
}

std::vector<Bone> Bones(const Skeleton& skeleton, const std::vector<glm::vec3>& joint_in_world_m, float size_m) {
  std::vector<Bone> bones;
  std::vector<bool> has_child(skeleton.JointCount(), false);
  for (int j = 1; j < skeleton.JointCount(); ++j) {
    const int parent = skeleton.parents[j];
    has_child[parent] = true;
    bones.push_back({joint_in_world_m[parent], joint_in_world_m[j], parent});
  }
  for (int j = 0; j < skeleton.JointCount(); ++j) {
    if (has_child[j]) continue;
    glm::vec3 tip_m;
    if (skeleton.end_sites_m[j]) {
      tip_m = *skeleton.end_sites_m[j];
    } else if (j > 0 && glm::length(skeleton.rest_offsets_m[j]) > kMinBoneLengthM) {
      tip_m = 0.5f * skeleton.rest_offsets_m[j];  // continue the incoming bone by half its length
    } else {
      tip_m = glm::vec3(0, 0.05f * size_m, 0);
    }
    bones.push_back({joint_in_world_m[j], joint_in_world_m[j] + tip_m, j});
  }
  std::erase_if(bones, [](const Bone& b) { return glm::length(b.to_m - b.from_m) <= kMinBoneLengthM; });
  return bones;
}

// Two unit vectors perpendicular to `axis` and to each other.
void Perpendiculars(const glm::vec3& axis, glm::vec3* u, glm::vec3* v) {
  const glm::vec3 helper = std::abs(axis.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
  *u = glm::normalize(glm::cross(helper, axis));
  *v = glm::cross(axis, *u);
}

void AddFace(std::span<const glm::vec3> corners_m, int joint, BodyMesh* mesh) {
  // Corners are a convex polygon, counter-clockwise seen from outside; one flat normal, a triangle fan.
  const glm::vec3 normal = glm::normalize(glm::cross(corners_m[1] - corners_m[0], corners_m[2] - corners_m[0]));
  const uint32_t first = static_cast<uint32_t>(mesh->positions_m.size());
  for (const glm::vec3& c : corners_m) {
    mesh->positions_m.push_back(c);
    mesh->normals.push_back(normal);
    mesh->joints.push_back(joint);
  }
  for (uint32_t k = 1; k + 1 < corners_m.size(); ++k) {
    mesh->indices.insert(mesh->indices.end(), {first, first + k, first + k + 1});
  }
}

void AddPrism(const Bone& bone, float thickness_m, BodyMesh* mesh) {
  const glm::vec3 axis = glm::normalize(bone.to_m - bone.from_m);
  glm::vec3 u, v;
  Perpendiculars(axis, &u, &v);
  std::array<glm::vec3, kSides> near_m, far_m;
  for (int k = 0; k < kSides; ++k) {
    const float angle = 2 * std::numbers::pi_v<float> * (k + 0.5f) / kSides;
    const glm::vec3 radial = std::cos(angle) * u + std::sin(angle) * v;
    near_m[k] = bone.from_m + 0.5f * thickness_m * radial;
    far_m[k] = bone.to_m + 0.5f * kTipRatio * thickness_m * radial;
  }
  for (int k = 0; k < kSides; ++k) {
    const int next = (k + 1) % kSides;
    // (u, v, axis) is right-handed, so going round k -> next is counter-clockwise seen from the tip.
    const std::array<glm::vec3, 4> side = {near_m[k], near_m[next], far_m[next], far_m[k]};
    AddFace(side, bone.joint, mesh);
  }
  std::array<glm::vec3, kSides> near_cap;
  std::reverse_copy(near_m.begin(), near_m.end(), near_cap.begin());  // faces -axis
  AddFace(near_cap, bone.joint, mesh);
  AddFace(far_m, bone.joint, mesh);
}

}  // namespace

BodyMesh BuildBodyMesh(const Skeleton& skeleton) {
  BodyMesh mesh;
  if (skeleton.JointCount() == 0) return mesh;
  const std::vector<glm::vec3> joint_in_world_m = RestJointPositions(skeleton);
  const float size_m = RestSizeM(skeleton);
  const float scale = size_m / kReferenceSizeM;
  for (const Bone& bone : Bones(skeleton, joint_in_world_m, size_m)) {
    const float length_m = glm::length(bone.to_m - bone.from_m);
    const float thickness_m =
        std::clamp(kThicknessPerLength * length_m, kMinThicknessM * scale, kMaxThicknessM * scale);
    AddPrism(bone, thickness_m, &mesh);
  }
  return mesh;
}

}  // namespace vid2rig
