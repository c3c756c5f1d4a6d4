#include "skeleton/retarget.h"

#include <gtest/gtest.h>

#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

using namespace body;

// A Mixamo-like rig built from a body-model take: every body joint renamed, with extra joints
// (a clavicle between chest and arm, a spine joint) that the mapping must skip over.
Take MixamoLike(const Take& body_take) {
  Take t = body_take;
  const char* names[] = {"mixamorig:Hips", "mixamorig:Spine1", "mixamorig:Neck", "mixamorig:Head",
                         "mixamorig:LeftArm", "mixamorig:LeftForeArm", "mixamorig:LeftHand",
                         "mixamorig:RightArm", "mixamorig:RightForeArm", "mixamorig:RightHand",
                         "mixamorig:LeftUpLeg", "mixamorig:LeftLeg", "mixamorig:LeftFoot",
                         "mixamorig:RightUpLeg", "mixamorig:RightLeg", "mixamorig:RightFoot"};
  for (int j = 0; j < kJointCount; ++j) t.skeleton.names[j] = names[j];
  return t;
}

TEST(Retarget, DetectsFamiliesByName) {
  const Take body = testing::SmoothRandomBodyTake(2, 0.3, 5);
  ASSERT_NE(DetectRigProfile(body.skeleton), nullptr);
  EXPECT_EQ(DetectRigProfile(body.skeleton)->name, "vid2rig body model");
  const Take mixamo = MixamoLike(body);
  ASSERT_NE(DetectRigProfile(mixamo.skeleton), nullptr);
  EXPECT_EQ(DetectRigProfile(mixamo.skeleton)->name, "CMU cgspeed / MotionBuilder / Mixamo");
  Take unknown = body;
  unknown.skeleton.names[5] = "Whatever";
  EXPECT_EQ(DetectRigProfile(unknown.skeleton), nullptr);
  EXPECT_FALSE(RetargetToBodyModel(unknown));
}

TEST(Retarget, BodyModelPositionsFollowTheSourceJoints) {
  const Take source = MixamoLike(testing::SmoothRandomBodyTake(30, 0.8, 9));
  const auto mapped = BodyModelPositions(source);
  ASSERT_TRUE(mapped);
  const auto truth = AllJointPositions(source.skeleton, source.animation);
  for (int f = 0; f < 30; ++f) {
    for (Joint j : {kLeftWrist, kRightKnee, kNeck, kLeftShoulder}) {
      EXPECT_NEAR(glm::distance((*mapped)[f * kJointCount + j], truth[f * kJointCount + j]), 0, 1e-6);
    }
  }
}

TEST(Retarget, RetargetedTakeReproducesLimbPositions) {
  const Take source = MixamoLike(testing::SmoothRandomBodyTake(40, 0.6, 4));
  const auto mapped = BodyModelPositions(source);
  const auto retargeted = RetargetToBodyModel(source);
  ASSERT_TRUE(retargeted);
  ASSERT_TRUE(IsBodyModel(retargeted->skeleton));
  EXPECT_EQ(retargeted->animation.frame_count, 40);
  EXPECT_NEAR(retargeted->subject_height_m, 1.75, 0.1);
  const auto back = AllJointPositions(retargeted->skeleton, retargeted->animation);
  // Limbs hang off the torso, so their accuracy depends on how rigid the derived torso is: within 2 cm.
  for (size_t i = 0; i < back.size(); ++i) EXPECT_LT(glm::distance(back[i], (*mapped)[i]), 0.02) << i;
}

}  // namespace
}  // namespace vid2rig
