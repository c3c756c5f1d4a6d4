#include "skeleton/retarget.h"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

using namespace body;

// Inserts a joint `name` just above `child`, taking `share` of the child's rest offset, and never
// rotated: every other joint keeps its world position in every frame. Inserted at the child's index, so
// the parents stay in DFS order.
void InsertJointAbove(Take* take, int child, const std::string& name, float share) {
  Skeleton& s = take->skeleton;
  Animation& a = take->animation;
  // Per-joint translations and an image track would need the same insertion; the takes here have neither.
  ASSERT_TRUE(a.local_translations_m.empty());
  ASSERT_FALSE(take->image.has_value());
  const int old_count = s.JointCount();
  for (int16_t& p : s.parents) p += p >= child;
  s.names.insert(s.names.begin() + child, name);
  s.parents.insert(s.parents.begin() + child, s.parents[child]);
  s.parents[child + 1] = static_cast<int16_t>(child);
  s.rest_offsets_m.insert(s.rest_offsets_m.begin() + child, share * s.rest_offsets_m[child]);
  s.rest_offsets_m[child + 1] *= 1 - share;
  s.end_sites_m.insert(s.end_sites_m.begin() + child, std::nullopt);
  std::vector<glm::quat> rotations;
  for (int f = 0; f < a.frame_count; ++f) {
    for (int j = 0; j < old_count; ++j) {
      if (j == child) rotations.push_back(glm::quat(1, 0, 0, 0));
      rotations.push_back(a.local_rotations[static_cast<size_t>(f) * old_count + j]);
    }
  }
  a.local_rotations = std::move(rotations);
}

// A Mixamo-like rig built from a body-model take: every body joint renamed, with extra joints the mapping
// must skip over: a spine joint between the hips and the chest, and a clavicle between the chest and each
// arm.
Take MixamoLike(const Take& body_take) {
  Take t = body_take;
  const char* names[] = {"mixamorig:Hips", "mixamorig:Spine1", "mixamorig:Neck", "mixamorig:Head",
                         "mixamorig:LeftArm", "mixamorig:LeftForeArm", "mixamorig:LeftHand",
                         "mixamorig:RightArm", "mixamorig:RightForeArm", "mixamorig:RightHand",
                         "mixamorig:LeftUpLeg", "mixamorig:LeftLeg", "mixamorig:LeftFoot",
                         "mixamorig:RightUpLeg", "mixamorig:RightLeg", "mixamorig:RightFoot"};
  for (int j = 0; j < kJointCount; ++j) t.skeleton.names[j] = names[j];
  // From the last index down, so the body-model indices still hold for the next insertion.
  InsertJointAbove(&t, kRightShoulder, "mixamorig:RightShoulder", 0.4f);
  InsertJointAbove(&t, kLeftShoulder, "mixamorig:LeftShoulder", 0.4f);
  InsertJointAbove(&t, kChest, "mixamorig:Spine", 0.5f);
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
  ASSERT_EQ(source.skeleton.JointCount(), kJointCount + 3);
  ASSERT_TRUE(source.Validate());
  const auto truth = AllJointPositions(source.skeleton, source.animation);
  const int count = source.skeleton.JointCount();
  const std::pair<Joint, const char*> checked[] = {
      {kLeftWrist, "mixamorig:LeftHand"}, {kRightKnee, "mixamorig:RightLeg"}, {kNeck, "mixamorig:Neck"},
      {kLeftShoulder, "mixamorig:LeftArm"}, {kChest, "mixamorig:Spine1"}};
  for (int f = 0; f < 30; ++f) {
    for (const auto& [j, name] : checked) {
      const int source_joint = source.skeleton.Find(name);
      ASSERT_GE(source_joint, 0) << name;
      EXPECT_NEAR(glm::distance((*mapped)[f * kJointCount + j], truth[f * count + source_joint]), 0, 1e-6) << name;
    }
  }
  // The inserted joints keep the body's positions: the same take without them maps to the same points.
  const auto plain = BodyModelPositions(testing::SmoothRandomBodyTake(30, 0.8, 9));
  ASSERT_TRUE(plain);
  for (size_t i = 0; i < plain->size(); ++i) {
    EXPECT_NEAR(glm::distance((*plain)[i], (*mapped)[i]), 0, 1e-5) << i;
  }
}

TEST(Retarget, RetargetedTakeReproducesLimbPositions) {
  const Take source = MixamoLike(testing::SmoothRandomBodyTake(40, 0.6, 4));
  const auto mapped = BodyModelPositions(source);
  ASSERT_TRUE(mapped);
  const auto retargeted = RetargetToBodyModel(source);
  ASSERT_TRUE(retargeted);
  ASSERT_TRUE(IsBodyModel(retargeted->skeleton));
  EXPECT_EQ(retargeted->animation.frame_count, 40);
  EXPECT_NEAR(retargeted->subject_height_m, 1.75, 0.1);
  const auto back = AllJointPositions(retargeted->skeleton, retargeted->animation);
  // Limbs hang off the torso, so their accuracy depends on how rigid the derived torso is: measured 3.5 mm
  // (fifteenth session), bounded at 5 mm.
  double worst_m = 0;
  for (size_t i = 0; i < back.size(); ++i) {
    worst_m = std::max(worst_m, static_cast<double>(glm::distance(back[i], (*mapped)[i])));
  }
  std::printf("worst joint %.1f mm off\n", 1e3 * worst_m);
  EXPECT_LT(worst_m, 0.005);
}

}  // namespace
}  // namespace vid2rig
