// skeleton/body_model.h — the 16-joint body model of the output contract.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include <glm/vec3.hpp>

#include "skeleton/skeleton.h"

namespace vid2rig::body {

// Joint indices, in the contract's order (which is depth-first: kParents[i] < i).
enum Joint : int {
  kAbdomen, kChest, kNeck, kHead,
  kLeftShoulder, kLeftElbow, kLeftWrist,
  kRightShoulder, kRightElbow, kRightWrist,
  kLeftHip, kLeftKnee, kLeftAnkle,
  kRightHip, kRightKnee, kRightAnkle,
  kJointCount
};

inline constexpr std::array<int16_t, kJointCount> kParents = {
    -1, kAbdomen, kChest, kNeck,
    kChest, kLeftShoulder, kLeftElbow,
    kChest, kRightShoulder, kRightElbow,
    kAbdomen, kLeftHip, kLeftKnee,
    kAbdomen, kRightHip, kRightKnee};

// Names in the joints file ("left_elbow") and as BVH / glTF nodes ("LeftElbow").
inline constexpr std::array<std::string_view, kJointCount> kFileNames = {
    "abdomen", "chest", "neck", "head",
    "left_shoulder", "left_elbow", "left_wrist",
    "right_shoulder", "right_elbow", "right_wrist",
    "left_hip", "left_knee", "left_ankle",
    "right_hip", "right_knee", "right_ankle"};
inline constexpr std::array<std::string_view, kJointCount> kNodeNames = {
    "Abdomen", "Chest", "Neck", "Head",
    "LeftShoulder", "LeftElbow", "LeftWrist",
    "RightShoulder", "RightElbow", "RightWrist",
    "LeftHip", "LeftKnee", "LeftAnkle",
    "RightHip", "RightKnee", "RightAnkle"};

// The 14 joints the tracker follows; abdomen and chest are derived from them.
inline constexpr std::array<Joint, 14> kTrackedJoints = {
    kNeck, kHead, kLeftShoulder, kLeftElbow, kLeftWrist, kRightShoulder, kRightElbow, kRightWrist,
    kLeftHip, kLeftKnee, kLeftAnkle, kRightHip, kRightKnee, kRightAnkle};

// Rest pose in the world frame (Y up, subject facing +Z, subject's left = +X), metres, for a subject
// of `height_m` standing on y = 0 in a T-pose: spine straight up, arms along ±X, legs straight down.
// Positions come from the anthropometric table; the End Sites are the head top, hand tip and toe.
std::array<glm::vec3, kJointCount> StandardRestPositions(double height_m);

// The body-model Skeleton of the T-pose above.
Skeleton StandardSkeleton(double height_m);

// The body-model Skeleton that best fits per-frame 3D joint positions [frame * kJointCount + joint]
// (world frame, metres): a T-pose whose limb bones have the median length over frames, and whose
// torso joints (hips under the abdomen; neck and shoulders on the chest) sit at their median place in
// the torso frame, so a rigid torso is reproduced exactly by the solver. End sites scale with height_m.
Skeleton FitSkeleton(std::span<const glm::vec3> joints_in_world_m, double height_m);

// True when the skeleton has exactly the body model's names and tree.
bool IsBodyModel(const Skeleton& skeleton);

}  // namespace vid2rig::body
