#include "converter/facing.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace vid2rig {
namespace {

// Head and neck joints of a person whose head (centre to neck 40 px) sits at (200, 150).
Pose2D HeadPose() {
  Pose2D pose;
  pose.joint_in_image_px[body::kHead] = {200, 150};
  pose.joint_in_image_px[body::kNeck] = {200, 190};
  return pose;
}

const cv::Scalar kSkinBgr(140, 170, 225);  // light skin, inside the YCrCb skin box
const cv::Scalar kHairBgr(30, 40, 60);      // dark brown hair

// A schematic head: a hair disc, with a skin face over most of it when seen from the front.
cv::Mat DrawHead(bool face_visible) {
  cv::Mat frame(400, 400, CV_8UC3, cv::Scalar(200, 200, 200));
  cv::circle(frame, {200, 150}, 30, kHairBgr, cv::FILLED);
  if (face_visible) {
    cv::ellipse(frame, {200, 156}, {22, 26}, 0, 0, 360, kSkinBgr, cv::FILLED);
    cv::circle(frame, {191, 150}, 3, cv::Scalar(40, 40, 40), cv::FILLED);  // eyes and mouth
    cv::circle(frame, {209, 150}, 3, cv::Scalar(40, 40, 40), cv::FILLED);
    cv::line(frame, {193, 168}, {207, 168}, cv::Scalar(60, 60, 150), 2);
  }
  return frame;
}

TEST(HeadColours, SkinForAFaceHairForTheBackOfAHead) {
  const Pose2D pose = HeadPose();
  const cv::Rect head = HeadRegion(pose, {400, 400});
  ASSERT_EQ(head, cv::Rect(170, 120, 60, 60));
  const HeadColours front = MeasureHeadColours(DrawHead(true)(head));
  const HeadColours back = MeasureHeadColours(DrawHead(false)(head));
  EXPECT_GT(front.skin, 0.6);
  EXPECT_LT(back.skin, 0.01);
  EXPECT_GT(back.hair, 0.9);
}

TEST(DetectFacing, SkinCueDecidesFrontAndHairDecidesBack) {
  FacingOptions options;
  options.use_face_detector = false;
  const FacingEvidence front = DetectFacing(DrawHead(true), HeadPose(), options);
  EXPECT_EQ(front.facing, Facing::kFront);
  EXPECT_TRUE(front.decided) << front.cue;
  const FacingEvidence back = DetectFacing(DrawHead(false), HeadPose(), options);
  EXPECT_EQ(back.facing, Facing::kBack);
  EXPECT_TRUE(back.decided) << back.cue;
}

// A dark blue swimming cap (Pose2Sim's subject wears one) is neither skin nor hair: seen from behind or with
// the face below the head's core, it must not read as the back of a head.
TEST(DetectFacing, ADarkColouredCapIsNotHair) {
  cv::Mat frame(400, 400, CV_8UC3, cv::Scalar(200, 200, 200));
  cv::circle(frame, {200, 150}, 30, cv::Scalar(120, 70, 10), cv::FILLED);  // BGR: dark blue
  EXPECT_LT(MeasureHeadColours(frame(HeadRegion(HeadPose(), frame.size()))).hair, 0.05);
  FacingOptions options;
  options.use_face_detector = false;
  const FacingEvidence evidence = DetectFacing(frame, HeadPose(), options);
  EXPECT_FALSE(evidence.decided) << evidence.cue;
  EXPECT_EQ(evidence.facing, Facing::kFront);
}

TEST(DetectFacing, BlankHeadRegionIsUndecidedFront) {
  // A synthetic figure with a plain grey head: no face, no skin, no hair.
  const cv::Mat frame(400, 400, CV_8UC3, cv::Scalar(128, 128, 128));
  const FacingEvidence evidence = DetectFacing(frame, HeadPose(), {});
  EXPECT_EQ(evidence.facing, Facing::kFront);
  EXPECT_FALSE(evidence.decided);
  EXPECT_FALSE(evidence.cue.empty());
}

TEST(DetectFacing, HeadOutsideTheFrameIsUndecided) {
  Pose2D pose;
  pose.joint_in_image_px[body::kHead] = {-100, -100};
  pose.joint_in_image_px[body::kNeck] = {-100, -60};
  const FacingEvidence evidence = DetectFacing(DrawHead(true), pose, {});
  EXPECT_FALSE(evidence.decided);
}

}  // namespace
}  // namespace vid2rig
