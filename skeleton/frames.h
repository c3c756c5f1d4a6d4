// skeleton/frames.h — orthonormal frames from two directions (shared by fitting and solving).
#pragma once

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

namespace vid2rig {

// Orthonormal frame (as columns) whose first axis is `primary` and whose second lies in the plane of
// `primary` and `secondary`, on its side. Returns false when the two are (nearly) parallel.
bool FrameFromAxes(glm::vec3 primary, glm::vec3 secondary, glm::mat3* frame);

// world_from_torso of the body model's abdomen or chest: columns (X: the hip or shoulder line from
// right to left, Y: up the spine, Z: forward). At rest it is the identity. Returns false when degenerate.
bool TorsoFrame(glm::vec3 spine_up, glm::vec3 right_to_left, glm::mat3* world_from_torso);

}  // namespace vid2rig
