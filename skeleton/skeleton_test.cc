#include "skeleton/skeleton.h"

#include <gtest/gtest.h>

#include "skeleton/body_model.h"

namespace vid2rig {
namespace {

TEST(Skeleton, BodyModelIsValidAndDepthFirst) {
  const Skeleton s = body::StandardSkeleton(1.75);
  ASSERT_TRUE(s.Validate());
  for (int j = 1; j < s.JointCount(); ++j) EXPECT_LT(s.parents[j], j);
  EXPECT_EQ(s.Find("LeftElbow"), body::kLeftElbow);
  EXPECT_EQ(s.Find("Nope"), -1);
  EXPECT_EQ(s.Children(body::kChest), (std::vector<int>{body::kNeck, body::kLeftShoulder, body::kRightShoulder}));
}

TEST(Skeleton, ValidateRejectsBrokenOrderDuplicatesAndNaN) {
  Skeleton s = body::StandardSkeleton(1.75);
  Skeleton bad_order = s;
  bad_order.parents[3] = 5;
  EXPECT_FALSE(bad_order.Validate());
  Skeleton duplicate = s;
  duplicate.names[5] = duplicate.names[4];
  EXPECT_FALSE(duplicate.Validate());
  Skeleton not_finite = s;
  not_finite.rest_offsets_m[2].y = std::nanf("");
  EXPECT_FALSE(not_finite.Validate());
  Skeleton two_roots = s;
  two_roots.parents[10] = -1;
  EXPECT_FALSE(two_roots.Validate());
}

TEST(Skeleton, RestJointPositionsAccumulateOffsets) {
  const Skeleton s = body::StandardSkeleton(2.0);
  const auto rest = RestJointPositions(s);
  const auto expected = body::StandardRestPositions(2.0);
  for (int j = 0; j < s.JointCount(); ++j) {
    EXPECT_NEAR(glm::distance(rest[j], expected[j]), 0, 1e-6) << s.names[j];
  }
}

}  // namespace
}  // namespace vid2rig
