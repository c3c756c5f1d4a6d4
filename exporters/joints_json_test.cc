#include "exporters/joints_json.h"

#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

std::string Write(const Take& take) {
  std::stringstream out;
  EXPECT_TRUE(WriteJointsJson(take, {}, out));
  return out.str();
}

TEST(JointsJson, FollowsTheContractForVideoTakes) {
  Take take = testing::SmoothRandomBodyTake(4, 0.5, 3);
  ImageTrack image{640, 480, {}, {}};
  for (int i = 0; i < 4 * body::kJointCount; ++i) {
    image.joints_in_image_px.emplace_back(i, 2 * i);
    image.confidence.push_back(i % 2 ? 1.0f : 0.25f);
  }
  take.image = image;
  const auto doc = nlohmann::json::parse(Write(take));
  EXPECT_EQ(doc["format"], "vid2rig-joints");
  EXPECT_EQ(doc["version"], 1);
  EXPECT_EQ(doc["width"], 640);
  EXPECT_EQ(doc["joints"][5], "left_elbow");
  ASSERT_EQ(doc["frames"].size(), 4u);
  EXPECT_DOUBLE_EQ(doc["frames"][1]["image"][3][1].get<double>(), 2.0 * (16 + 3));
  EXPECT_DOUBLE_EQ(doc["frames"][0]["confidence"][0].get<double>(), 0.25);
  const auto world = AllJointPositions(take.skeleton, take.animation);
  EXPECT_NEAR(doc["frames"][2]["world"][6][0].get<double>(), world[2 * 16 + 6].x, 1e-5);
}

TEST(JointsJson, ReadsBackThroughTheSolver) {
  Take take = testing::SmoothRandomBodyTake(25, 0.8, 4);
  std::stringstream in(Write(take));
  const auto back = ReadJointsJson(in, {});
  ASSERT_TRUE(back) << back.error().message;
  const auto a = AllJointPositions(take.skeleton, take.animation);
  const auto b = AllJointPositions(back->skeleton, back->animation);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_LT(glm::distance(a[i], b[i]), 1e-4) << i;
}

TEST(JointsJson, GenericSkeletonsKeepTheirNamesAndParents) {
  Take take = testing::SmoothRandomBodyTake(2, 0.3, 4);
  take.skeleton.names[3] = "Skull";
  const auto doc = nlohmann::json::parse(Write(take));
  EXPECT_EQ(doc["joints"][3], "Skull");
  EXPECT_EQ(doc["parents"][5], 4);
  EXPECT_FALSE(doc["frames"][0].contains("image"));
  std::stringstream in(doc.dump());
  EXPECT_FALSE(ReadJointsJson(in, {}));  // only the body model converts back to a rig
}

TEST(JointsJson, ValidatorNamesDefects) {
  std::stringstream good(Write(testing::SmoothRandomBodyTake(3, 0.3, 4)));
  EXPECT_TRUE(ValidateJointsJson(good).empty());
  auto doc = nlohmann::json::parse(Write(testing::SmoothRandomBodyTake(3, 0.3, 4)));
  doc["frames"][1]["world"].erase(2);
  doc["frames"][2]["confidence"][0] = 7;
  std::stringstream broken(doc.dump());
  const auto defects = ValidateJointsJson(broken);
  ASSERT_EQ(defects.size(), 2u);
  EXPECT_NE(defects[0].find("frame 1"), std::string::npos);
  EXPECT_NE(defects[1].find("confidence"), std::string::npos);
  std::stringstream garbage("{not json");
  EXPECT_EQ(ValidateJointsJson(garbage).size(), 1u);
}

}  // namespace
}  // namespace vid2rig
