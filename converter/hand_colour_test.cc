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

// Straightens the arm of `wrist` at `angle_rad` from hanging straight down, outward (away from the image
// centre), keeping its bone lengths.
void PlaceArm(Pose2D* pose, int wrist, float angle_rad) {
  auto& p = pose->joint_in_image_px;
  const int elbow = body::kParents[wrist], shoulder = body::kParents[elbow];
  const float out = p[shoulder].x < 160 ? -1.0f : 1.0f;
  const float upper = Distance(p[elbow], p[shoulder]), forearm = Distance(p[wrist], p[elbow]);
  const cv::Point2f direction(out * std::sin(angle_rad), std::cos(angle_rad));
  p[elbow] = p[shoulder] + direction * upper;
  p[wrist] = p[elbow] + direction * forearm;
}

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
  for (int wrist : {body::kLeftWrist, body::kRightWrist}) PlaceArm(&pose, wrist, 0.3f);  // 17 degrees out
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

// Gaussian noise (sigma 18 grey levels) to print on cloth, so that LK can hold it.
cv::Mat Texture(int seed) {
  cv::Mat texture(kImageSize, CV_8UC3);
  cv::RNG(seed).fill(texture, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(18));
  return texture;
}

// Draw() with the texture on the shirt and trousers only: the skin, and `plain` (CV_8UC1) if given, stay
// plain.
Scene DrawTextured(const Pose2D& pose, const cv::Mat& texture, const cv::Mat& plain = {}) {
  Scene s = Draw(pose);
  cv::Mat skin;
  cv::inRange(s.bgr, kSkin, kSkin, skin);
  cv::Mat cloth = s.mask & ~skin;
  if (!plain.empty()) cloth &= ~plain;
  cv::Mat textured = s.bgr + texture;
  textured.copyTo(s.bgr, cloth);
  return s;
}

// Image bone lengths of a pose, per child joint, for the tracker's bounds.
std::array<float, body::kJointCount> BonePx(const Pose2D& pose) {
  std::array<float, body::kJointCount> bone_px{};
  for (int j = 1; j < body::kJointCount; ++j) {
    bone_px[j] = Distance(pose.joint_in_image_px[j], pose.joint_in_image_px[body::kParents[j]]);
  }
  return bone_px;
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

// The left hand's search from the pose's left elbow, with the face and neck excluded within 12 px.
HandSearch Search(const std::array<cv::Point2f, body::kJointCount>& p, float reach_px, cv::Point2f predicted_px) {
  return {.elbow_px = p[body::kLeftElbow], .reach_px = reach_px, .head_px = p[body::kHead], .neck_px = p[body::kNeck],
          .head_radius_px = 12, .predicted_px = predicted_px};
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
  // Predicted where a lost track would leave it: the old wrist position.
  const std::optional<HandTip> found =
      FindHandTip(later.bgr, later.mask, *model, Search(p, reach, rest.joint_in_image_px[body::kLeftWrist]), {});
  ASSERT_TRUE(found.has_value());
  // The drawn hand's round cap reaches half its width (4 px) past the tip; the old wrist is 30 px away.
  EXPECT_LT(Distance(found->tip_px, drawn_tip), 5.0f) << found->tip_px << " vs " << drawn_tip;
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
  const std::optional<HandTip> found = FindHandTip(later.bgr, later.mask, *model, Search(p, reach, p[body::kLeftWrist]), {});
  EXPECT_FALSE(found.has_value()) << found->tip_px;
}

// A wrist drifted onto the other hand (as Xia old_13's right wrist did, onto the left hand 100 px away)
// predicts that hand, but its blob comes within half a hand of the other wrist: the own hand's blob is
// taken while there is one; with the own hand hidden, the other's is taken and flagged as shared.
TEST(HandColour, TheOtherHandsBlobIsTakenOnlyWhenThereIsNoOther) {
  const Pose2D rest = StandingPose();
  const Scene first = Draw(rest);
  const std::optional<HandColourModel> model = LearnHandColour(first.bgr, rest, first.mask, HandPx(), {});
  ASSERT_TRUE(model.has_value());
  Pose2D moved = rest;
  const cv::Point2f own_tip = SwingLeftForearmAgainstTheThigh(&moved);
  const auto& p = moved.joint_in_image_px;
  const cv::Point2f other_wrist = p[body::kRightWrist];
  const cv::Point2f other_tip = other_wrist + (other_wrist - p[body::kRightElbow]) *
                                                  static_cast<float>(HandPx() / Distance(other_wrist, p[body::kRightElbow]));
  const float reach = Distance(p[body::kLeftElbow], other_tip) + 5;  // both hands within reach
  HandSearch search = Search(p, reach, other_tip);
  const Scene both = Draw(moved);
  // The premise: without the other wrist, the blob nearest the prediction is the other hand.
  const std::optional<HandTip> unaware = FindHandTip(both.bgr, both.mask, *model, search, {});
  ASSERT_TRUE(unaware.has_value());
  EXPECT_LT(Distance(unaware->tip_px, other_tip), 6.0f) << unaware->tip_px;
  search.other_wrist_px = other_wrist;
  search.other_hand_radius_px = 0.5f * static_cast<float>(HandPx());
  const std::optional<HandTip> own = FindHandTip(both.bgr, both.mask, *model, search, {});
  ASSERT_TRUE(own.has_value());
  EXPECT_LT(Distance(own->tip_px, own_tip), 5.0f) << own->tip_px << " vs " << own_tip;
  EXPECT_FALSE(own->shared_with_other_hand);
  // The left hand gloved and sleeved in shirt colour: only the other hand is skin.
  Scene hidden = Draw(moved, kShirt, kShirt);
  cv::line(hidden.bgr, p[body::kLeftWrist], own_tip, kShirt, 8);
  cv::line(hidden.bgr, p[body::kRightElbow], other_wrist, kSkin, 7);
  cv::line(hidden.bgr, other_wrist, other_tip, kSkin, 8);
  const std::optional<HandTip> shared = FindHandTip(hidden.bgr, hidden.mask, *model, search, {});
  ASSERT_TRUE(shared.has_value());
  EXPECT_LT(Distance(shared->tip_px, other_tip), 6.0f) << shared->tip_px;
  EXPECT_TRUE(shared->shared_with_other_hand);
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
  const std::optional<HandTip> found = FindHandTip(later.bgr, later.mask, *model, Search(p, reach, p[body::kLeftWrist]), {});
  EXPECT_FALSE(found.has_value()) << found->tip_px;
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
  const cv::Mat texture = Texture(3);
  const auto render = [&](const Pose2D& pose) { return DrawTextured(pose, texture); };
  TrackerOptions options;
  options.hand_colour = hand_colour;
  JointTracker tracker(options, BonePx(start), kHeight * kPixelsPerMetre);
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

// The left arm, plain shirt and skin that LK cannot hold, swings from hanging (0.3 rad out) to `raised_rad`
// from straight down, out sideways, in `swing_frames` frames, and holds for 4; the trunk and legs are
// textured, so they track. Returns the errors at the end.
SwingResult RaiseTheLeftArm(float raised_rad, int swing_frames, bool pull) {
  const Pose2D start = StandingPose();
  const cv::Mat texture = Texture(7);
  const int shoulder = body::kLeftShoulder, elbow = body::kLeftElbow, wrist = body::kLeftWrist;
  const auto render = [&](const Pose2D& pose) {
    cv::Mat arm(kImageSize, CV_8U, cv::Scalar(0));  // the left arm stays plain
    const auto& p = pose.joint_in_image_px;
    cv::line(arm, p[shoulder], p[elbow], 255, 11), cv::line(arm, p[elbow], p[wrist], 255, 9);
    return DrawTextured(pose, texture, arm);
  };
  TrackerOptions options;
  options.colour_wrist_pulls_elbow = pull;
  const std::array<float, body::kJointCount> bone_px = BonePx(start);
  JointTracker tracker(options, bone_px, kHeight * kPixelsPerMetre);
  const Scene first = render(start);
  cv::Mat gray;
  cv::cvtColor(first.bgr, gray, cv::COLOR_BGR2GRAY);
  tracker.Start(gray, start, first.mask, first.bgr);
  EXPECT_TRUE(tracker.has_hand_colour());
  Pose2D truth = start, tracked;
  for (int frame = 1; frame <= swing_frames + 4; ++frame) {
    const float t = std::min(1.0f, static_cast<float>(frame) / static_cast<float>(swing_frames));
    PlaceArm(&truth, wrist, 0.3f + (raised_rad - 0.3f) * t);
    const Scene scene = render(truth);
    cv::cvtColor(scene.bgr, gray, cv::COLOR_BGR2GRAY);
    tracked = tracker.Track(gray, scene.mask, scene.bgr);
    // Both arm bounds hold in the output whichever end moved (the figure does not grow: growth 1).
    const auto& p = tracked.joint_in_image_px;
    const float slack = 1 + static_cast<float>(options.bone_slack);
    EXPECT_LE(Distance(p[elbow], p[shoulder]), slack * bone_px[elbow] + 0.5f) << "frame " << frame;
    EXPECT_LE(Distance(p[wrist], p[elbow]), slack * bone_px[wrist] + 0.5f) << "frame " << frame;
  }
  // The premise: both arm joints end lost, so the bone rule decides which of them gives way.
  EXPECT_TRUE(tracker.lost()[elbow]);
  EXPECT_TRUE(tracker.lost()[wrist]);
  return {Distance(tracked.joint_in_image_px[wrist], truth.joint_in_image_px[wrist]),
          Distance(tracked.joint_in_image_px[elbow], truth.joint_in_image_px[elbow])};
}

// A lost wrist the hand colour places on the raised hand, farther from the lost elbow (left behind) than
// the forearm's bound, pulls the elbow up after it; without that, the bone rule moves the wrist back
// toward the elbow.
TEST(HandColour, AHandFoundByItsColourPullsItsLostElbowAfterIt) {
  const SwingResult pulled = RaiseTheLeftArm(2.0f, 3, true);  // 115 degrees from hanging, in 3 frames
  const SwingResult held = RaiseTheLeftArm(2.0f, 3, false);
  EXPECT_LT(pulled.wrist_error_px, 5.0f);
  EXPECT_LT(pulled.elbow_error_px, 7.0f);
  EXPECT_GT(held.wrist_error_px, 2 * pulled.wrist_error_px + 5);
  EXPECT_GT(held.elbow_error_px, 2 * pulled.elbow_error_px + 3);
  std::printf("arm raised: wrist %.1f px, elbow %.1f px off (%.1f and %.1f px without the pull)\n",
              pulled.wrist_error_px, pulled.elbow_error_px, held.wrist_error_px, held.elbow_error_px);
}

}  // namespace
}  // namespace vid2rig
