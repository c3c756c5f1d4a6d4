#include "skeleton/frames.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace vid2rig {

bool FrameFromAxes(glm::vec3 primary, glm::vec3 secondary, glm::mat3* frame) {
  const float primary_length = glm::length(primary);
  if (!(primary_length > 1e-9f)) return false;
  const glm::vec3 e1 = primary / primary_length;
  glm::vec3 e2 = secondary - glm::dot(secondary, e1) * e1;
  const float e2_length = glm::length(e2);
  if (!(e2_length > 1e-6f * std::max(1.0f, glm::length(secondary)))) return false;
  e2 /= e2_length;
  *frame = glm::mat3(e1, e2, glm::cross(e1, e2));
  return true;
}

bool HasSpineDirection(glm::vec3 spine_up, glm::vec3 right_to_left) {
  return glm::length(spine_up) > kMinSpineShare * glm::length(right_to_left);
}

bool TorsoFrame(glm::vec3 spine_up, glm::vec3 right_to_left, glm::mat3* world_from_torso) {
  if (!HasSpineDirection(spine_up, right_to_left)) return false;
  glm::mat3 f;  // columns: spine, lateral, spine x lateral = -forward
  if (!FrameFromAxes(spine_up, right_to_left, &f)) return false;
  *world_from_torso = glm::mat3(f[1], f[0], -f[2]);
  return true;
}

}  // namespace vid2rig
