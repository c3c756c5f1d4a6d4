// skeleton/frames.h — orthonormal frames from two directions (shared by fitting and solving).
#pragma once

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

namespace vid2rig {

// Orthonormal frame (as columns) whose first axis is `primary` and whose second lies in the plane of
// `primary` and `secondary`, on its side. Returns false when the two are (nearly) parallel.
bool FrameFromAxes(glm::vec3 primary, glm::vec3 secondary, glm::mat3* frame);

// A spine shorter than this share of the hip or shoulder width has no direction of its own: two joints on
// one point (CMU's Neck sits on Spine1) whose difference is float noise from a file's transforms (1e-6 m)
// would otherwise turn the torso at random.
inline constexpr float kMinSpineShare = 1e-3f;
bool HasSpineDirection(glm::vec3 spine_up, glm::vec3 right_to_left);

// world_from_torso of the body model's abdomen or chest: columns (X: the hip or shoulder line from
// right to left, Y: up the spine, Z: forward). At rest it is the identity. Returns false when degenerate:
// parallel axes, or a spine under kMinSpineShare of the width.
bool TorsoFrame(glm::vec3 spine_up, glm::vec3 right_to_left, glm::mat3* world_from_torso);

}  // namespace vid2rig
