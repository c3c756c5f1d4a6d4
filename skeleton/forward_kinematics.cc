#include "skeleton/forward_kinematics.h"

namespace vid2rig {

bool ForwardKinematicsJob::Validate() const {
  return skeleton && animation && output && frame >= 0 && frame < animation->frame_count &&
         animation->local_rotations.size() ==
             static_cast<size_t>(animation->frame_count) * skeleton->JointCount();
}

bool ForwardKinematicsJob::Run() const {
  if (!Validate()) return false;
  const int joints = skeleton->JointCount();
  output->joint_in_world_m.resize(joints);
  output->world_from_joint.resize(joints);
  const size_t base = static_cast<size_t>(frame) * joints;
  for (int j = 0; j < joints; ++j) {
    const glm::quat& parent_from_joint = animation->local_rotations[base + j];
    const int parent = skeleton->parents[j];
    if (parent < 0) {
      output->joint_in_world_m[j] = animation->root_translations_m[frame];
      output->world_from_joint[j] = parent_from_joint;
      continue;
    }
    const glm::vec3 joint_in_parent_m = animation->local_translations_m.empty()
                                            ? skeleton->rest_offsets_m[j]
                                            : animation->local_translations_m[base + j];
    const glm::quat& world_from_parent = output->world_from_joint[parent];
    output->joint_in_world_m[j] = output->joint_in_world_m[parent] + world_from_parent * joint_in_parent_m;
    output->world_from_joint[j] = glm::normalize(world_from_parent * parent_from_joint);
  }
  return true;
}

std::vector<glm::vec3> AllJointPositions(const Skeleton& skeleton, const Animation& animation) {
  const int joints = skeleton.JointCount();
  std::vector<glm::vec3> positions(static_cast<size_t>(animation.frame_count) * joints);
  WorldPose pose;
  ForwardKinematicsJob job{&skeleton, &animation, 0, &pose};
  for (int f = 0; f < animation.frame_count; ++f) {
    job.frame = f;
    job.Run();
    std::copy(pose.joint_in_world_m.begin(), pose.joint_in_world_m.end(), positions.begin() + size_t(f) * joints);
  }
  return positions;
}

void TransformWorld(const glm::quat& world_rotation, float scale, Take* take) {
  // Conjugating every local rotation by R and rotating every offset keeps the rest rotations identity
  // while the whole figure (rest pose and motion) turns by R: R·T(t)·Q0·T(o1)·Q1… = T(Rt)·(RQ0R⁻¹)·T(Ro1)…
  const glm::quat inverse = glm::inverse(world_rotation);
  Skeleton& s = take->skeleton;
  Animation& a = take->animation;
  for (auto& o : s.rest_offsets_m) o = scale * (world_rotation * o);
  for (auto& e : s.end_sites_m) {
    if (e) *e = scale * (world_rotation * *e);
  }
  for (auto& t : a.root_translations_m) t = scale * (world_rotation * t);
  for (auto& t : a.local_translations_m) t = scale * (world_rotation * t);
  for (auto& q : a.local_rotations) q = glm::normalize(world_rotation * q * inverse);
}

}  // namespace vid2rig
