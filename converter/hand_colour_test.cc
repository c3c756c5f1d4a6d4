#include "converter/hand_colour.h"

#include "converter/tracker.h"

#include <cmath>
#include <cstdio>
#include <optional>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "skeleton/anthropometry.h"

namespace vid2rig {
namespace {

constexpr double kHeight = 1.75;
constexpr double kPixelsPerMetre = 100;
const cv::Size kImageSize(320, 240);
const cv::Scalar kWall(150, 170, 160), kShirt(170, 60, 40), kTrousers(70, 80, 60), kSkin(110, 150, 210);

float Distance(cv::Point2f a, cv::Point2f b) { return std::hypot(a.x - b.x, a.y - b.y); }

double HandPx() { return anthropometry::kHand * kHeight * kPixelsPerMetre; }

struct SwingResult {
  float wrist_error_px, elbow_error_px;  // at the end of the swing
};

// The rest body in the image, its feet near the bottom, with the arms hanging a little out from the body
// (the standard rest pose is a T-pose).
Pose2D StandingPose() {
  const auto rest = body::StandardRestPositions(kHeight);
  Pose2D pose;
  for (int j = 0; j < body::kJointCount; ++j) {
    pose.joint_in_image_px[j] = cv::Point2f(static_cast<float>(160 + kPixelsPerMetre * rest[j].x),
                                            static_cast<float>(210 - kPixelsPerMetre * rest[j].y));
    pose.confidence[j] = 1;
  }
  auto& p = pose.joint_in_image_px;
  for (int wrist : {body::kLeftWrist, body::kRightWrist}) {
    const int elbow = body::kParents[wrist], shoulder = body::kParents[elbow];
    const float out = p[shoulder].x < 160 ? -1.0f : 1.0f;
    const float upper = Distance(p[elbow], p[shoulder]), forearm = Distance(p[wrist], p[elbow]);
    const cv::Point2f down(out * std::sin(0.3f), std::cos(0.3f));  // 17 degrees out from vertical
    p[elbow] = p[shoulder] + down * upper;
    p[wrist] = p[elbow] + down * forearm;
  }
  return pose;
}

struct Scene {
  cv::Mat bgr, mask;
};

// A figure drawn in colour: shirt trunk and upper arms, trousers, and skin for the head, the neck, the
// forearms (short sleeves) and the hands, a hand's length past each wrist along the forearm.
Scene Draw(const Pose2D& pose, const cv::Scalar& shirt = kShirt, const cv::Scalar& forearm = kSkin) {
  const auto& p = pose.joint_in_image_px;
  Scene s{cv::Mat(kImageSize, CV_8UC3, kWall), cv::Mat::zeros(kImageSize, CV_8U)};
  const auto limb = [&](int a, int b, const cv::Scalar& colour, int width) {
    cv::line(s.bgr, p[a], p[b], colour, width);
    cv::line(s.mask, p[a], p[b], 255, width);
  };
  using namespace body;
  for (int hip : {kLeftHip, kRightHip}) limb(kAbdomen, hip, kTrousers, 14);
  limb(kLeftHip, kLeftKnee, kTrousers, 12), limb(kLeftKnee, kLeftAnkle, kTrousers, 11);
  limb(kRightHip, kRightKnee, kTrousers, 12), limb(kRightKnee, kRightAnkle, kTrousers, 11);
  // The trunk: a quad over shoulders and hips.
  const std::vector<cv::Point> trunk = {p[kLeftShoulder], p[kRightShoulder], p[kRightHip], p[kLeftHip]};
  cv::fillConvexPoly(s.bgr, trunk, shirt), cv::fillConvexPoly(s.mask, trunk, 255);
  limb(kHead, kNeck, kSkin, 8);
  cv::circle(s.bgr, p[kHead], 9, kSkin, cv::FILLED), cv::circle(s.mask, p[kHead], 9, 255, cv::FILLED);
  for (int wrist : {kLeftWrist, kRightWrist}) {
    const int elbow = kParents[wrist];
    limb(kParents[elbow], elbow, shirt, 9);
    limb(elbow, wrist, forearm, 7);
    const cv::Point2f d = p[wrist] - p[elbow];
    const cv::Point2f tip = p[wrist] + d * static_cast<float>(HandPx() / std::hypot(d.x, d.y));
    cv::line(s.bgr, p[wrist], tip, kSkin, 8), cv::line(s.mask, p[wrist], tip, 255, 8);
  }
  return s;
}

// The same pose with the left forearm swung in toward the body, `angle_rad` from hanging straight down
// (0.35: against the thigh, one blob with the body, so the silhouette has no thin end there). Returns the
// drawn hand tip.
cv::Point2f SwingLeftForearmAgainstTheThigh(Pose2D* pose, float angle_rad = 0.35f) {
  auto& p = pose->joint_in_image_px;
  const cv::Point2f elbow = p[body::kLeftElbow], to_wrist = p[body::kLeftWrist] - elbow;
  const float forearm = std::hypot(to_wrist.x, to_wrist.y);
  // Toward the body.
  const float side = p[body::kLeftHip].x < elbow.x ? -1.0f : 1.0f;
  const cv::Point2f unit(side * std::sin(angle_rad), std::cos(angle_rad));
  p[body::kLeftWrist] = elbow + unit * forearm;
  return p[body::kLeftWrist] + unit * static_cast<float>(HandPx());
}

TEST(HandColour, FindsAHandLyingAgainstTheBodyByItsColour) {
  const Pose2D rest = StandingPose();
  const Scene first = Draw(rest);
  const std::optional<HandColourModel> model = LearnHandColour(first.bgr, rest, first.mask, HandPx(), {});
  ASSERT_TRUE(model.has_value());
  EXPECT_GT(model->hand_share, 0.9);

  Pose2D moved = rest;
  const cv::Point2f drawn_tip = SwingLeftForearmAgainstTheThigh(&moved);
  const Scene later = Draw(moved);
  const auto& p = moved.joint_in_image_px;
  const float reach = 1.1f * (Distance(p[body::kLeftWrist], p[body::kLeftElbow]) + static_cast<float>(HandPx()));
  cv::Point2f tip;
  // Predicted where a lost track would leave it: the old wrist position.
  ASSERT_TRUE(FindHandTip(later.bgr, later.mask, *model, p[body::kLeftElbow], reach, p[body::kHead], p[body::kNeck],
                          12, rest.joint_in_image_px[body::kLeftWrist], {}, &tip));
  // The drawn hand's round cap reaches half its width (4 px) past the tip; the old wrist is 30 px away.
  EXPECT_LT(Distance(tip, drawn_tip), 5.0f) << tip << " vs " << drawn_tip;
}

TEST(HandColour, ClothesOfTheHandsColourTurnTheCueOff) {
  const Pose2D rest = StandingPose();
  const Scene scene = Draw(rest, kSkin);  // a skin-coloured shirt (or a shirtless subject)
  EXPECT_FALSE(LearnHandColour(scene.bgr, rest, scene.mask, HandPx(), {}).has_value());
}

// A big skin-coloured print on the shirt passes the ratio test (the hands' colour is rarer on the clothes
// than on the hands) but covers too much of the clothes: the cue must stay off.
TEST(HandColour, ASkinColouredPrintOnTheShirtTurnsTheCueOff) {
  const Pose2D rest = StandingPose();
  Scene scene = Draw(rest);
  const auto& p = rest.joint_in_image_px;
  const cv::Point2f centre = 0.5f * (p[body::kNeck] + p[body::kAbdomen]);
  cv::rectangle(scene.bgr, cv::Rect(cvRound(centre.x) - 8, cvRound(centre.y) - 8, 16, 16), kSkin, cv::FILLED);
  EXPECT_FALSE(LearnHandColour(scene.bgr, rest, scene.mask, HandPx(), {}).has_value());
  HandColourOptions lenient;
  lenient.max_body_share = 1;  // the same print allowed: the cue comes on, so the share test is what refused
  EXPECT_TRUE(LearnHandColour(scene.bgr, rest, scene.mask, HandPx(), lenient).has_value());
}

TEST(HandColour, TheFaceAndNeckAreNotAHand) {
  const Pose2D rest = StandingPose();
  const Scene first = Draw(rest);
  const std::optional<HandColourModel> model = LearnHandColour(first.bgr, rest, first.mask, HandPx(), {});
  ASSERT_TRUE(model.has_value());
  // Gloved in shirt colour now: the only skin near the elbow is the face and neck.
  Pose2D raised = rest;
  auto& p = raised.joint_in_image_px;
  p[body::kLeftElbow] = p[body::kLeftShoulder] + cv::Point2f(0, -25);
  p[body::kLeftWrist] = p[body::kLeftElbow] + cv::Point2f(0, -20);
  Scene later = Draw(raised, kShirt, kShirt);
  const cv::Point2f tip_from = p[body::kLeftWrist];
  cv::line(later.bgr, tip_from, tip_from + cv::Point2f(0, -static_cast<float>(HandPx())), kShirt, 8);
  const float reach = 90;  // covers the head
  ASSERT_LT(Distance(p[body::kHead], p[body::kLeftElbow]), reach);
  cv::Point2f tip;
  EXPECT_FALSE(FindHandTip(later.bgr, later.mask, *model, p[body::kLeftElbow], reach, p[body::kHead], p[body::kNeck],
                           12, p[body::kLeftWrist], {}, &tip))
      << tip;
}

// Prints 2 x 2 skin-coloured specks over the clothes (shirt and trousers), on about 1 in 6 of the cells.
void PrintSpecks(Scene* scene, const cv::Scalar& shirt) {
  cv::RNG rng(5);
  const cv::Mat original = scene->bgr.clone();
  for (int y = 0; y + 1 < kImageSize.height; y += 2) {
    for (int x = 0; x + 1 < kImageSize.width; x += 2) {
      const cv::Vec3b c = original.at<cv::Vec3b>(y, x);
      const bool cloth = cv::Scalar(c[0], c[1], c[2]) == shirt || cv::Scalar(c[0], c[1], c[2]) == kTrousers;
      if (cloth && rng.uniform(0, 6) == 0) cv::rectangle(scene->bgr, cv::Rect(x, y, 2, 2), kSkin, cv::FILLED);
    }
  }
}

TEST(HandColour, SpecksOfSkinColourOnPrintedClothAreNotAHand) {
  const Pose2D rest = StandingPose();
  Scene first = Draw(rest);
  PrintSpecks(&first, kShirt);
  const std::optional<HandColourModel> model = LearnHandColour(first.bgr, rest, first.mask, HandPx(), {});
  ASSERT_TRUE(model.has_value());
  // Later the hands are in gloves of the shirt's colour: only the specks are skin near the elbow.
  Scene later = Draw(rest, kShirt, kShirt);
  const auto& p = rest.joint_in_image_px;
  for (int wrist : {body::kLeftWrist, body::kRightWrist}) {
    const cv::Point2f d = p[wrist] - p[body::kParents[wrist]];
    const cv::Point2f tip = p[wrist] + d * static_cast<float>(HandPx() / std::hypot(d.x, d.y));
    cv::line(later.bgr, p[wrist], tip, kShirt, 8);
  }
  PrintSpecks(&later, kShirt);
  const float reach = 1.1f * (Distance(p[body::kLeftWrist], p[body::kLeftElbow]) + static_cast<float>(HandPx()));
  cv::Point2f tip;
  EXPECT_FALSE(FindHandTip(later.bgr, later.mask, *model, p[body::kLeftElbow], reach, p[body::kHead], p[body::kNeck],
                           12, p[body::kLeftWrist], {}, &tip))
      << tip;
}

// The tracker end to end: the left forearm swings from hanging beside the body to across the belly in two
// frames (about 15 px a frame at the wrist), plain skin that LK loses, in front of the shirt, where the
// silhouette shows no hand. The clothes are textured, so the trunk tracks. With the cue the lost wrist is
// re-found on the hand; without it, it is not.
// glued_elbow_px > 0: the tracker starts with the left elbow that far out from the body (as a lost elbow
// left behind; the silhouette pulls it to the end of the upper arm on frame 1, still 4-5 px off), and still
// grey texture covers that spot and the wrist's start from frame 1 on, so that both stay lost (checked).
// swing_frames: how many frames the hand takes to cross (2: about 15 px a frame at the wrist).
SwingResult SwingAcrossTheBelly(bool hand_colour, float glued_elbow_px = 0, float swing_frames = 2) {
  const Pose2D start = StandingPose();
  Pose2D end = start;
  SwingLeftForearmAgainstTheThigh(&end, 1.2f);  // across the belly, in front of the shirt
  cv::RNG rng(3);
  cv::Mat texture(kImageSize, CV_8UC3);
  rng.fill(texture, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(18));
  const auto render = [&](const Pose2D& pose) {
    Scene s = Draw(pose);
    cv::Mat cloth;  // texture on the shirt and trousers only (the skin stays plain)
    cv::inRange(s.bgr, kSkin, kSkin, cloth);
    cloth = s.mask & ~cloth;
    cv::Mat textured = s.bgr + texture;
    textured.copyTo(s.bgr, cloth);
    return s;
  };
  std::array<float, body::kJointCount> bone_px{};
  for (int j = 1; j < body::kJointCount; ++j) {
    bone_px[j] = Distance(start.joint_in_image_px[j], start.joint_in_image_px[body::kParents[j]]);
  }
  TrackerOptions options;
  options.hand_colour = hand_colour;
  JointTracker tracker(options, bone_px, kHeight * kPixelsPerMetre);
  const Scene first = render(start);
  cv::Mat gray;
  cv::cvtColor(first.bgr, gray, cv::COLOR_BGR2GRAY);
  Pose2D tracker_start = start;
  const cv::Point2f elbow = start.joint_in_image_px[body::kLeftElbow];
  const float outward = elbow.x > start.joint_in_image_px[body::kAbdomen].x ? 1.0f : -1.0f;
  tracker_start.joint_in_image_px[body::kLeftElbow].x += outward * glued_elbow_px;
  tracker.Start(gray, tracker_start, first.mask, first.bgr);
  EXPECT_EQ(tracker.has_hand_colour(), hand_colour);
  cv::Mat grey_cover(21, 21, CV_8U), cover;  // grey texture: nothing of the hands' colour in it
  cv::RNG(5).fill(grey_cover, cv::RNG::UNIFORM, 0, 256);
  cv::cvtColor(grey_cover, cover, cv::COLOR_GRAY2BGR);
  const cv::Point glued(tracker_start.joint_in_image_px[body::kLeftElbow]);
  const cv::Point wrist_start(start.joint_in_image_px[body::kLeftWrist]);
  Pose2D truth = start, tracked;
  for (int frame = 1; frame <= 8; ++frame) {
    const float t = std::min(1.0f, frame / swing_frames);
    truth.joint_in_image_px[body::kLeftWrist] =
        start.joint_in_image_px[body::kLeftWrist] * (1 - t) + end.joint_in_image_px[body::kLeftWrist] * t;
    Scene scene = render(truth);
    if (glued_elbow_px > 0) {
      cover.copyTo(scene.bgr(cv::Rect(glued.x - 10, glued.y - 10, 21, 21)));
      cover.copyTo(scene.bgr(cv::Rect(wrist_start.x - 10, wrist_start.y - 10, 21, 21)));
    }
    cv::cvtColor(scene.bgr, gray, cv::COLOR_BGR2GRAY);
    tracked = tracker.Track(gray, scene.mask, scene.bgr);
    if (glued_elbow_px > 0) {
      EXPECT_TRUE(tracker.lost()[body::kLeftElbow]) << "glued elbow, frame " << frame;
      EXPECT_TRUE(tracker.lost()[body::kLeftWrist]) << "glued elbow, frame " << frame;
    }
  }
  return {Distance(tracked.joint_in_image_px[body::kLeftWrist], truth.joint_in_image_px[body::kLeftWrist]),
          Distance(tracked.joint_in_image_px[body::kLeftElbow], truth.joint_in_image_px[body::kLeftElbow])};
}

TEST(HandColour, TheTrackerReFindsAFastHandInFrontOfTheBody) {
  const float with_cue = SwingAcrossTheBelly(true).wrist_error_px, without = SwingAcrossTheBelly(false).wrist_error_px;
  EXPECT_LT(with_cue, 5.0f);
  EXPECT_GT(without, 2 * with_cue + 5);  // the clip is hard: without the cue the wrist is elsewhere
  std::printf("left wrist error after the swing: %.1f px with the hand-colour cue, %.1f px without\n", with_cue, without);
}

// The wrist the hand colour placed is kept, and not moved on to a thin end of the silhouette that the
// arm-end rule finds from a wrong (lost) elbow: with the elbow started 12 px out and the hand crossing in
// one frame, the arm-end rule took the wrist 13 px up the forearm from the second frame on (10.6 px off at
// the end, against 3.5 px when it leaves a colour-placed wrist alone).
TEST(HandColour, AWristPlacedByTheColourIsNotMovedByTheArmEndRule) {
  const SwingResult swing = SwingAcrossTheBelly(true, 12, 1);
  EXPECT_LT(swing.wrist_error_px, 5.0f);
  EXPECT_GT(swing.elbow_error_px, 2.0f);  // the premise: the elbow the arm-end rule works from is off
}

}  // namespace
}  // namespace vid2rig
