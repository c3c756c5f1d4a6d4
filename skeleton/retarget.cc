#include "skeleton/retarget.h"

#include <fmt/format.h>

#include "skeleton/anthropometry.h"
#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/positions_to_rotations.h"

namespace vid2rig {
namespace {

using namespace body;

constexpr RigProfile kProfiles[] = {
    {"vid2rig body model",
     {"Chest", "Neck", "Head", "LeftShoulder", "LeftElbow", "LeftWrist", "RightShoulder", "RightElbow", "RightWrist",
      "LeftHip", "LeftKnee", "LeftAnkle", "RightHip", "RightKnee", "RightAnkle"}},
    {"CMU cgspeed / MotionBuilder / Mixamo",
     {"Spine2|Spine1", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm", "RightHand",
      "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot"}},
    {"CMU 3ds Max",
     {"Chest2|Chest", "Neck", "Head", "LeftShoulder", "LeftElbow", "LeftWrist", "RightShoulder", "RightElbow",
      "RightWrist", "LeftHip", "LeftKnee", "LeftAnkle", "RightHip", "RightKnee", "RightAnkle"}},
    {"Bandai Namco",
     {"Chest", "Neck", "Head", "UpperArm_L", "LowerArm_L", "Hand_L", "UpperArm_R", "LowerArm_R", "Hand_R",
      "UpperLeg_L", "LowerLeg_L", "Foot_L", "UpperLeg_R", "LowerLeg_R", "Foot_R"}},
    {"iClone CC",
     {"CC_Base_Spine02", "CC_Base_NeckTwist01", "CC_Base_Head", "CC_Base_L_Upperarm", "CC_Base_L_Forearm",
      "CC_Base_L_Hand", "CC_Base_R_Upperarm", "CC_Base_R_Forearm", "CC_Base_R_Hand", "CC_Base_L_Thigh",
      "CC_Base_L_Calf", "CC_Base_L_Foot", "CC_Base_R_Thigh", "CC_Base_R_Calf", "CC_Base_R_Foot"}},
};

// Body joints the 15 profile slots fill, in slot order.
constexpr Joint kSlots[15] = {kChest, kNeck, kHead, kLeftShoulder, kLeftElbow, kLeftWrist, kRightShoulder,
                              kRightElbow, kRightWrist, kLeftHip, kLeftKnee, kLeftAnkle, kRightHip, kRightKnee,
                              kRightAnkle};

std::string_view WithoutNamespace(std::string_view name) {
  const size_t colon = name.rfind(':');
  return colon == std::string_view::npos ? name : name.substr(colon + 1);
}

int FindJoint(const Skeleton& skeleton, std::string_view alternatives) {
  while (!alternatives.empty()) {
    const size_t bar = alternatives.find('|');
    const std::string_view name = alternatives.substr(0, bar);
    for (int j = 0; j < skeleton.JointCount(); ++j) {
      if (WithoutNamespace(skeleton.names[j]) == name) return j;
    }
    if (bar == std::string_view::npos) break;
    alternatives.remove_prefix(bar + 1);
  }
  return -1;
}

}  // namespace

const RigProfile* DetectRigProfile(const Skeleton& skeleton) {
  for (const RigProfile& profile : kProfiles) {
    bool all = true;
    for (std::string_view name : profile.joints) all = all && FindJoint(skeleton, name) >= 0;
    if (all) return &profile;
  }
  return nullptr;
}

Expected<std::vector<glm::vec3>> BodyModelPositions(const Take& source) {
  if (auto status = source.Validate(); !status) return std::unexpected(status.error());
  const RigProfile* profile = DetectRigProfile(source.skeleton);
  if (!profile) {
    return MakeError(ErrorKind::kInput, "the rig's joint names match no known family (CMU, Mixamo, Bandai, iClone) "
                                        "so it cannot be mapped onto the body model");
  }
  int source_joint[15];
  for (int s = 0; s < 15; ++s) source_joint[s] = FindJoint(source.skeleton, profile->joints[s]);
  const int head = source_joint[2];
  const auto& head_end = source.skeleton.end_sites_m[head];
  const float abdomen_fraction = static_cast<float>((anthropometry::kAbdomen - anthropometry::kHip) /
                                                    (anthropometry::kChest - anthropometry::kHip));
  std::vector<glm::vec3> out(static_cast<size_t>(source.animation.frame_count) * kJointCount);
  WorldPose pose;
  ForwardKinematicsJob fk{&source.skeleton, &source.animation, 0, &pose};
  for (int f = 0; f < source.animation.frame_count; ++f) {
    fk.frame = f;
    fk.Run();
    glm::vec3* p = &out[static_cast<size_t>(f) * kJointCount];
    for (int s = 0; s < 15; ++s) p[kSlots[s]] = pose.joint_in_world_m[source_joint[s]];
    if (head_end) p[kHead] += 0.5f * (pose.world_from_joint[head] * *head_end);
    const glm::vec3 hip_centre = 0.5f * (p[kLeftHip] + p[kRightHip]);
    p[kAbdomen] = hip_centre + abdomen_fraction * (p[kChest] - hip_centre);
  }
  return out;
}

Expected<Take> RetargetToBodyModel(const Take& source) {
  Expected<std::vector<glm::vec3>> positions = BodyModelPositions(source);
  if (!positions) return std::unexpected(positions.error());
  // Height from the first frame: head top above the lowest ankle, plus the ankle height.
  const glm::vec3* first = positions->data();
  const double head_to_ankle = first[kHead].y - std::min(first[kLeftAnkle].y, first[kRightAnkle].y);
  const double height_m = head_to_ankle / (anthropometry::kHeadCentre - anthropometry::kAnkle);
  Take take;
  take.subject_height_m = source.subject_height_m > 0 ? source.subject_height_m : height_m;
  take.skeleton = FitSkeleton(*positions, take.subject_height_m);
  take.image = std::nullopt;
  PositionsToRotationsJob job;
  job.skeleton = &take.skeleton;
  job.joints_in_world_m = *positions;
  job.fps = source.animation.fps;
  job.output = &take.animation;
  if (auto status = job.Run(); !status) return std::unexpected(status.error());
  return take;
}

}  // namespace vid2rig
