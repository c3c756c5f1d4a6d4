#include "exporters/units.h"

#include <gtest/gtest.h>

#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

TEST(Units, GuessesFromTheFigureHeight) {
  const Skeleton metres = body::StandardSkeleton(1.75);
  EXPECT_EQ(GuessUnits(metres, 1).name, "metres");
  Take t = testing::SmoothRandomBodyTake(1, 0, 1);
  TransformWorld(glm::identity<glm::quat>(), 100, &t);  // centimetres
  EXPECT_DOUBLE_EQ(GuessUnits(t.skeleton, 1).metres_per_unit, 0.01);
  Take cmu = testing::SmoothRandomBodyTake(1, 0, 1);
  TransformWorld(glm::identity<glm::quat>(), 1 / (0.0254 / 0.45), &cmu);  // CMU's 1/0.45 inch
  EXPECT_NEAR(GuessUnits(cmu.skeleton, 1).metres_per_unit, 0.0254 / 0.45, 1e-12);
  Take mm = testing::SmoothRandomBodyTake(1, 0, 1);
  TransformWorld(glm::identity<glm::quat>(), 1000, &mm);
  EXPECT_DOUBLE_EQ(GuessUnits(mm.skeleton, 1).metres_per_unit, 0.001);
}

TEST(Units, NormalizeTurnsZUpCentimetresIntoYUpMetres) {
  const Take truth = testing::SmoothRandomBodyTake(5, 0.4, 2);
  Take z_up = truth;
  // Y up -> Z up (+90° about X), in centimetres: what an iClone or 3ds Max file looks like.
  TransformWorld(glm::angleAxis(glm::half_pi<float>(), glm::vec3(1, 0, 0)), 100, &z_up);
  ASSERT_EQ(GuessUpAxis(z_up.skeleton), 2);
  ASSERT_TRUE(NormalizeUnits({}, &z_up));
  const auto a = AllJointPositions(truth.skeleton, truth.animation);
  const auto b = AllJointPositions(z_up.skeleton, z_up.animation);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_LT(glm::distance(a[i], b[i]), 1e-5);
}

TEST(Units, WhatWasGuessedIsSaid) {
  Take inches = testing::SmoothRandomBodyTake(1, 0, 1);
  TransformWorld(glm::angleAxis(glm::half_pi<float>(), glm::vec3(1, 0, 0)), 1 / 0.0254f, &inches);  // Z up
  std::string note;
  ASSERT_TRUE(NormalizeUnits({}, &inches, &note));
  EXPECT_NE(note.find("the file states no unit: read as inches, since its figure is "), std::string::npos) << note;
  EXPECT_NE(note.find("--input-scale"), std::string::npos) << note;
  EXPECT_NE(note.find("Z up, turned to Y up"), std::string::npos) << note;
  Take given_unit = inches;
  ImportOptions given;
  given.metres_per_unit = 0.0254;
  given.fix_up_axis = false;
  ASSERT_TRUE(NormalizeUnits(given, &given_unit, &note));
  EXPECT_EQ(note, "");  // nothing guessed, nothing said
  Take metres = testing::SmoothRandomBodyTake(1, 0, 1);
  ASSERT_TRUE(NormalizeUnits({}, &metres, &note));
  EXPECT_EQ(note, "");  // a Y-up figure in metres is no surprise
}

TEST(Units, ExplicitScaleWinsOverTheGuess) {
  Take t = testing::SmoothRandomBodyTake(2, 0.4, 2);
  ImportOptions options;
  options.metres_per_unit = 2;
  const float before = t.skeleton.rest_offsets_m[body::kLeftElbow].x;
  ASSERT_TRUE(NormalizeUnits(options, &t));
  EXPECT_FLOAT_EQ(t.skeleton.rest_offsets_m[body::kLeftElbow].x, 2 * before);
}

}  // namespace
}  // namespace vid2rig
