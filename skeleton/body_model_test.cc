#include "skeleton/body_model.h"

#include <gtest/gtest.h>

#include <glm/gtc/quaternion.hpp>

#include "skeleton/anthropometry.h"

namespace vid2rig {
namespace {

using namespace body;

TEST(BodyModel, RestPoseFollowsTheAnthropometricTable) {
  const double h = 1.80;
  const auto p = StandardRestPositions(h);
  EXPECT_NEAR(p[kLeftShoulder].y, anthropometry::kShoulder * h, 1e-6);
  EXPECT_NEAR(p[kLeftShoulder].x, anthropometry::kShoulderHalfWidth * h, 1e-6);  // not the paper's 0.1259
  EXPECT_NEAR(p[kLeftKnee].y, anthropometry::kKnee * h, 1e-5);  // Winter's 0.285 H above the floor
  EXPECT_NEAR(p[kLeftAnkle].y, anthropometry::kAnkle * h, 1e-5);
  EXPECT_NEAR(glm::distance(p[kLeftShoulder], p[kLeftElbow]), anthropometry::kUpperArm * h, 1e-6);
  EXPECT_NEAR(glm::distance(p[kLeftHip], p[kRightHip]), anthropometry::kHipWidth * h, 1e-6);
}

TEST(BodyModel, TPoseHasLeftOnPlusXArmsHorizontalLegsDown) {
  const auto p = StandardRestPositions(1.75);
  EXPECT_GT(p[kLeftWrist].x, p[kLeftElbow].x);
  EXPECT_GT(p[kLeftElbow].x, p[kLeftShoulder].x);
  EXPECT_LT(p[kRightWrist].x, 0);
  EXPECT_FLOAT_EQ(p[kLeftWrist].y, p[kLeftShoulder].y);
  EXPECT_FLOAT_EQ(p[kLeftAnkle].x, p[kLeftHip].x);
  EXPECT_GT(p[kHead].y, p[kNeck].y);
  for (const auto& q : p) EXPECT_EQ(q.z, 0);
}

TEST(BodyModel, StandardSkeletonMatchesTheContract) {
  const Skeleton s = StandardSkeleton(1.75);
  ASSERT_TRUE(IsBodyModel(s));
  EXPECT_EQ(s.names[kAbdomen], "Abdomen");
  EXPECT_EQ(s.names[kRightAnkle], "RightAnkle");
  ASSERT_TRUE(s.end_sites_m[kHead].has_value());
  EXPECT_NEAR(RestJointPositions(s)[kHead].y + s.end_sites_m[kHead]->y, 1.75, 1e-5);  // head top = H
  EXPECT_FALSE(s.end_sites_m[kLeftElbow].has_value());
}

TEST(BodyModel, FitSkeletonRecoversBonesDespiteOutliersAndPose) {
  // Truth: a 1.6 m body whose torso is turned and tilted; every third frame carries an outlier on the
  // left forearm. The fitted rest offsets must equal the truth's (median ignores the outliers).
  const Skeleton truth = StandardSkeleton(1.6);
  const auto rest = RestJointPositions(truth);
  const glm::quat turn = glm::angleAxis(0.7f, glm::normalize(glm::vec3(0.2f, 1, 0.3f)));
  std::vector<glm::vec3> frames;
  for (int f = 0; f < 7; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      glm::vec3 p = turn * (rest[j] - rest[kAbdomen]) + glm::vec3(0, rest[kAbdomen].y, 0);
      if (f % 3 == 0 && j == kLeftWrist) p.x += 0.2f;
      frames.push_back(p);
    }
  }
  const Skeleton fitted = FitSkeleton(frames, 1.6);
  ASSERT_TRUE(IsBodyModel(fitted));
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_NEAR(glm::distance(fitted.rest_offsets_m[j], truth.rest_offsets_m[j]), 0, 1e-5) << kFileNames[j];
  }
}

}  // namespace
}  // namespace vid2rig
