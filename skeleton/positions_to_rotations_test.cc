#include "skeleton/positions_to_rotations.h"

#include <gtest/gtest.h>

#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

using namespace body;

Animation Solve(const Skeleton& skeleton, const std::vector<glm::vec3>& positions) {
  Animation out;
  PositionsToRotationsJob job;
  job.skeleton = &skeleton;
  job.joints_in_world_m = positions;
  job.output = &out;
  EXPECT_TRUE(job.Run());
  return out;
}

TEST(PositionsToRotations, ForwardKinematicsGivesThePositionsBack) {
  // Large random motion (±1.5 rad per axis per joint) over 200 frames.
  const Take truth = testing::SmoothRandomBodyTake(200, 1.5, 11);
  const auto positions = AllJointPositions(truth.skeleton, truth.animation);
  const Animation solved = Solve(truth.skeleton, positions);
  ASSERT_TRUE(solved.Validate(truth.skeleton));
  const auto back = AllJointPositions(truth.skeleton, solved);
  double worst = 0;
  for (size_t i = 0; i < positions.size(); ++i) worst = std::max(worst, double(glm::distance(back[i], positions[i])));
  EXPECT_LT(worst, 1e-4);
}

// A rig whose neck joint sits on its chest (CMU's Neck on Spine1) has no spine direction there. Read from
// BVH the two are one point; read from FBX they are float noise apart. Both must give one figure: the
// noise once turned the chest at random and put the arms 0.4 m off.
TEST(PositionsToRotations, ANeckOnTheChestSolvesAlikeExactOrWithFloatNoise) {
  const Take truth = testing::SmoothRandomBodyTake(40, 0.6, 4);
  std::vector<glm::vec3> exact = AllJointPositions(truth.skeleton, truth.animation);
  std::vector<glm::vec3> noisy = exact;
  for (int f = 0; f < 40; ++f) {
    glm::vec3* e = &exact[static_cast<size_t>(f) * kJointCount];
    glm::vec3* n = &noisy[static_cast<size_t>(f) * kJointCount];
    e[kNeck] = e[kChest];
    n[kNeck] = n[kChest] + glm::vec3((f % 3 - 1) * 1e-6f, ((f * 7) % 5 - 2) * 1e-6f, ((f * 3) % 4 - 1.5f) * 1e-6f);
  }
  const Skeleton fitted_exact = FitSkeleton(exact, 1.75), fitted_noisy = FitSkeleton(noisy, 1.75);
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_LT(glm::distance(fitted_exact.rest_offsets_m[j], fitted_noisy.rest_offsets_m[j]), 1e-4f) << j;
  }
  const auto a = AllJointPositions(fitted_exact, Solve(fitted_exact, exact));
  const auto b = AllJointPositions(fitted_noisy, Solve(fitted_noisy, noisy));
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, double(glm::distance(a[i], b[i])));
  EXPECT_LT(worst, 1e-3);
}

// Left arm: the shoulder swings the arm forward and the elbow flexes; the solver must put all of the
// bend in the elbow's hinge axis (local -Y for the left elbow), with no twist at the elbow.
TEST(PositionsToRotations, ElbowsAndKneesBendAboutTheirHinge) {
  Take truth = testing::SmoothRandomBodyTake(60, 0, 1);
  for (int f = 0; f < 60; ++f) {
    glm::quat* q = &truth.animation.local_rotations[f * kJointCount];
    const float t = f / 59.0f;
    q[kLeftShoulder] = glm::angleAxis(0.8f * t, glm::vec3(0, 1, 0)) * glm::angleAxis(-0.6f, glm::vec3(1, 0, 0)) *
                       glm::angleAxis(0.4f, glm::vec3(0, 0, 1));
    q[kLeftElbow] = glm::angleAxis(0.3f + 1.8f * t, glm::vec3(0, -1, 0));
    q[kRightKnee] = glm::angleAxis(0.3f + 1.5f * t, glm::vec3(1, 0, 0));  // above the 12° "straight" band
    q[kRightHip] = glm::angleAxis(-0.7f * t, glm::vec3(1, 0, 0)) * glm::angleAxis(0.3f, glm::vec3(0, 1, 0));
  }
  const auto positions = AllJointPositions(truth.skeleton, truth.animation);
  const Animation solved = Solve(truth.skeleton, positions);
  for (int f = 0; f < 60; ++f) {
    const glm::quat elbow = solved.Rotation(f, kLeftElbow, kJointCount);
    const glm::quat knee = solved.Rotation(f, kRightKnee, kJointCount);
    // A rotation about axis a has a vector part parallel to a.
    const glm::vec3 elbow_axis = glm::normalize(glm::vec3(elbow.x, elbow.y, elbow.z)) * (elbow.w < 0 ? -1.f : 1.f);
    const glm::vec3 knee_axis = glm::normalize(glm::vec3(knee.x, knee.y, knee.z)) * (knee.w < 0 ? -1.f : 1.f);
    EXPECT_GT(glm::dot(elbow_axis, glm::vec3(0, -1, 0)), 0.9999f) << f;
    EXPECT_GT(glm::dot(knee_axis, glm::vec3(1, 0, 0)), 0.9999f) << f;
    const float elbow_angle = 2 * std::acos(std::abs(elbow.w));
    EXPECT_NEAR(elbow_angle, 0.3f + 1.8f * f / 59.0f, 1e-3) << f;
  }
}

// A leg that straightens fully and bends again, with jitter around straight: the hip's twist must
// not flip (no 180° jump between frames) and the knee stays a forward hinge.
TEST(PositionsToRotations, StraightLimbsDoNotFlipTheTwist) {
  Take truth = testing::SmoothRandomBodyTake(90, 0, 1);
  for (int f = 0; f < 90; ++f) {
    glm::quat* q = &truth.animation.local_rotations[f * kJointCount];
    const float bend = 0.9f * std::abs(std::cos(f / 89.0f * 3.14159f)) + 0.01f * std::sin(f * 2.1f);
    q[kLeftKnee] = glm::angleAxis(bend, glm::vec3(1, 0, 0));
    q[kLeftHip] = glm::angleAxis(-0.4f, glm::vec3(1, 0, 0));
  }
  const auto positions = AllJointPositions(truth.skeleton, truth.animation);
  const Animation solved = Solve(truth.skeleton, positions);
  for (int f = 1; f < 90; ++f) {
    const glm::quat a = solved.Rotation(f - 1, kLeftHip, kJointCount);
    const glm::quat b = solved.Rotation(f, kLeftHip, kJointCount);
    EXPECT_GT(glm::dot(a, b), std::cos(glm::radians(10.f) / 2)) << "hip turned > 10° between frames at " << f;
    const auto back = AllJointPositions(truth.skeleton, solved);
    EXPECT_LT(glm::distance(back[f * kJointCount + kLeftAnkle], positions[f * kJointCount + kLeftAnkle]), 1e-4);
  }
}

TEST(PositionsToRotations, RefusesWrongSkeletonAndNonFiniteInput) {
  const Skeleton body = StandardSkeleton(1.75);
  std::vector<glm::vec3> positions(kJointCount, glm::vec3(0, 1, 0));
  positions[5].x = std::nanf("");
  Animation out;
  PositionsToRotationsJob job{&body, positions, 30, {}, &out};
  EXPECT_FALSE(job.Run());
  Skeleton other = body;
  other.names[3] = "Skull";
  positions[5].x = 0;
  PositionsToRotationsJob wrong{&other, positions, 30, {}, &out};
  EXPECT_FALSE(wrong.Run());
  PositionsToRotationsJob bad_options{&body, positions, 30, {.straight_limb_deg = 120}, &out};
  EXPECT_FALSE(bad_options.Run());
}

}  // namespace
}  // namespace vid2rig
