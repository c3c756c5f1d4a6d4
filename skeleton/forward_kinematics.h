// skeleton/forward_kinematics.h — joint poses in the world from local rotations (ozz-style job).
#pragma once

#include <span>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "skeleton/animation.h"

namespace vid2rig {

// World pose of one frame: where each joint is and how it is turned.
struct WorldPose {
  std::vector<glm::vec3> joint_in_world_m;     // joint origin, world frame, metres
  std::vector<glm::quat> world_from_joint;     // joint orientation (rest = identity)
};

// Computes the world pose of `frame`. Inputs are borrowed; `output` is resized as needed.
struct ForwardKinematicsJob {
  const Skeleton* skeleton = nullptr;
  const Animation* animation = nullptr;
  int frame = 0;
  WorldPose* output = nullptr;

  bool Validate() const;
  bool Run() const;  // false when Validate() fails
};

// Convenience: joint positions of every frame, world frame, metres, [frame * joint_count + joint].
std::vector<glm::vec3> AllJointPositions(const Skeleton& skeleton, const Animation& animation);

// Rotates and scales a take's world frame in place: every position p becomes scale * (world_rotation * p).
// Used to bring foreign rigs to metres and Y up (e.g. iClone's Z-up centimetres).
void TransformWorld(const glm::quat& world_rotation, float scale, Take* take);

}  // namespace vid2rig
