#include "skeleton/forward_kinematics.h"

#include <gtest/gtest.h>

#include "skeleton/body_model.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

using namespace body;

TEST(ForwardKinematics, RestAnimationGivesRestPositionsMovedByTheRoot) {
  Take take = testing::SmoothRandomBodyTake(1, 0, 1);
  take.animation.root_translations_m[0] = glm::vec3(1, 2, 3);
  const auto positions = AllJointPositions(take.skeleton, take.animation);
  const auto rest = RestJointPositions(take.skeleton);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_NEAR(glm::distance(positions[j], rest[j] - rest[0] + glm::vec3(1, 2, 3)), 0, 1e-6);
  }
}

TEST(ForwardKinematics, ElbowFlexionMovesOnlyTheWristForward) {
  Take take = testing::SmoothRandomBodyTake(1, 0, 1);
  const glm::quat flex = glm::angleAxis(glm::radians(90.f), glm::vec3(0, -1, 0));  // left elbow hinge
  take.animation.local_rotations[kLeftElbow] = flex;
  const auto p = AllJointPositions(take.skeleton, take.animation);
  const float forearm = glm::length(take.skeleton.rest_offsets_m[kLeftWrist]);
  EXPECT_NEAR(p[kLeftWrist].z - p[kLeftElbow].z, forearm, 1e-5);  // toward the camera (+Z)
  EXPECT_NEAR(p[kLeftWrist].x, p[kLeftElbow].x, 1e-5);
}

TEST(ForwardKinematics, JobRefusesBadInput) {
  Take take = testing::SmoothRandomBodyTake(3, 0.5, 2);
  WorldPose pose;
  EXPECT_FALSE((ForwardKinematicsJob{&take.skeleton, &take.animation, 3, &pose}.Run()));
  EXPECT_FALSE((ForwardKinematicsJob{&take.skeleton, nullptr, 0, &pose}.Run()));
  EXPECT_TRUE((ForwardKinematicsJob{&take.skeleton, &take.animation, 2, &pose}.Run()));
  EXPECT_EQ(pose.joint_in_world_m.size(), static_cast<size_t>(kJointCount));
}

TEST(ForwardKinematics, TransformWorldRotatesAndScalesEveryPosition) {
  Take take = testing::SmoothRandomBodyTake(10, 0.7, 3);
  const auto before = AllJointPositions(take.skeleton, take.animation);
  const glm::quat r = glm::angleAxis(-glm::half_pi<float>(), glm::vec3(1, 0, 0));
  TransformWorld(r, 0.01f, &take);
  const auto after = AllJointPositions(take.skeleton, take.animation);
  for (size_t i = 0; i < before.size(); ++i) EXPECT_NEAR(glm::distance(after[i], 0.01f * (r * before[i])), 0, 1e-6);
}

}  // namespace
}  // namespace vid2rig
