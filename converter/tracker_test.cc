#include "converter/tracker.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "converter/segmentation.h"
#include "skeleton/anthropometry.h"

namespace vid2rig {
namespace {

constexpr double kHeight = 1.75;
constexpr double kPixelsPerMetre = 100;
const cv::Size kImageSize(320, 240);
const cv::Point2f kStep(1.2f, 0.6f);  // figure motion per frame, pixels
const cv::Point2f kGrowthCentre(140, 112);  // image point a growing figure is scaled about (its middle)

// The rest body in the image, its feet near the bottom, shifted and then scaled about kGrowthCentre.
Pose2D RestImagePose(cv::Point2f shift, float scale = 1) {
  const auto rest = body::StandardRestPositions(kHeight);
  Pose2D pose;
  for (int j = 0; j < body::kJointCount; ++j) {
    const cv::Point2f at_start(static_cast<float>(140 + kPixelsPerMetre * rest[j].x),
                               static_cast<float>(200 - kPixelsPerMetre * rest[j].y));
    pose.joint_in_image_px[j] = kGrowthCentre + (at_start + shift - kGrowthCentre) * scale;
    pose.confidence[j] = 1;
  }
  return pose;
}

std::array<float, body::kJointCount> BoneLengthsPx() {
  const Pose2D pose = RestImagePose({0, 0});
  std::array<float, body::kJointCount> length{};
  for (int j = 1; j < body::kJointCount; ++j) {
    const cv::Point2f d = pose.joint_in_image_px[j] - pose.joint_in_image_px[body::kParents[j]];
    length[j] = std::hypot(d.x, d.y);
  }
  return length;
}

// A stick-figure silhouette of the pose: thick limbs, head disc, hands and feet beyond the end joints.
cv::Mat FigureMask(const Pose2D& pose) {
  namespace a = anthropometry;
  cv::Mat mask = cv::Mat::zeros(kImageSize, CV_8U);
  const auto& p = pose.joint_in_image_px;
  const float h = static_cast<float>(kHeight * kPixelsPerMetre);
  for (int j = 1; j < body::kJointCount; ++j) cv::line(mask, p[body::kParents[j]], p[j], 255, 12);
  cv::circle(mask, p[body::kHead], static_cast<int>((a::kHeadTop - a::kHeadCentre) * h), 255, -1);
  for (int wrist : {body::kLeftWrist, body::kRightWrist}) {
    const cv::Point2f dir = p[wrist] - p[body::kParents[wrist]];
    cv::line(mask, p[wrist], p[wrist] + dir * static_cast<float>(a::kHand * h / std::hypot(dir.x, dir.y)), 255, 10);
  }
  for (int ankle : {body::kLeftAnkle, body::kRightAnkle}) {
    cv::line(mask, p[ankle], p[ankle] + cv::Point2f(0, static_cast<float>(a::kAnkle * h)), 255, 12);
  }
  cv::rectangle(mask, cv::Rect(cv::Point(p[body::kRightShoulder]), cv::Point(p[body::kLeftHip])), 255, -1);
  return mask;
}

// A blurred noise texture that moves rigidly with the figure (the whole image translates).
class MovingTexture {
 public:
  MovingTexture() {
    cv::Mat noise(kImageSize.height + 100, kImageSize.width + 100, CV_8U);
    cv::RNG rng(11);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
    cv::GaussianBlur(noise, texture_, cv::Size(), 2.0);
    cv::normalize(texture_, texture_, 20, 235, cv::NORM_MINMAX);
  }
  // The texture as the figure moves: shifted, then scaled about kGrowthCentre (as RestImagePose).
  cv::Mat Frame(cv::Point2f shift, float scale = 1) const {
    const cv::Matx23d m(scale, 0, scale * (shift.x - 50 - kGrowthCentre.x) + kGrowthCentre.x, 0, scale,
                        scale * (shift.y - 50 - kGrowthCentre.y) + kGrowthCentre.y);
    cv::Mat frame;
    cv::warpAffine(texture_, frame, m, kImageSize, cv::INTER_LINEAR);
    return frame;
  }

 private:
  cv::Mat texture_;
};

float Distance(cv::Point2f a, cv::Point2f b) { return std::hypot(a.x - b.x, a.y - b.y); }

struct TrackRun {
  std::vector<Pose2D> tracked, truth;
  std::vector<std::array<bool, body::kJointCount>> lost;
};

// How the figure moves per frame: a shift in pixels, and a growth by this fraction of its start size
// (coming toward the camera).
struct Motion {
  cv::Point2f step_px = kStep;
  float growth_per_frame = 0;
};

// Tracks `frames` frames of the moving texture; `edit(frame_index, image, mask)` alters a frame first.
template <typename Edit>
TrackRun TrackMovingFigure(int frames, Edit edit, const TrackerOptions& options = {}, Motion motion = {}) {
  const MovingTexture texture;
  JointTracker tracker(options, BoneLengthsPx());
  TrackRun run;
  for (int f = 0; f < frames; ++f) {
    const cv::Point2f shift = motion.step_px * static_cast<float>(f);
    const float scale = 1 + motion.growth_per_frame * static_cast<float>(f);
    const Pose2D truth = RestImagePose(shift, scale);
    cv::Mat image = texture.Frame(shift, scale), mask = FigureMask(truth);
    edit(f, truth, &image, &mask);
    if (f == 0) {
      tracker.Start(image, truth, mask);
      run.tracked.push_back(truth);
    } else {
      run.tracked.push_back(tracker.Track(image, mask));
    }
    run.truth.push_back(truth);
    run.lost.push_back(tracker.lost());
  }
  return run;
}

void ExpectTrackedWithin(const TrackRun& run, float tolerance_px, int skip_joint = -1) {
  for (size_t f = 0; f < run.tracked.size(); ++f) {
    for (int j : body::kTrackedJoints) {
      if (j == skip_joint) continue;
      EXPECT_LT(Distance(run.tracked[f].joint_in_image_px[j], run.truth[f].joint_in_image_px[j]), tolerance_px)
          << "frame " << f << " joint " << body::kFileNames[j];
    }
  }
}

TEST(Tracker, FollowsATranslatingTexture) {
  const TrackRun run = TrackMovingFigure(20, [](int, const Pose2D&, cv::Mat*, cv::Mat*) {});
  ExpectTrackedWithin(run, 1.0f);
  for (int j : body::kTrackedJoints) EXPECT_GT(run.tracked.back().confidence[j], 0.9f) << body::kFileNames[j];
  // Derived torso joints follow.
  EXPECT_LT(Distance(run.tracked.back().joint_in_image_px[body::kAbdomen], run.truth.back().joint_in_image_px[body::kAbdomen]), 1.0f);
}

TEST(Tracker, SurvivesABrightnessDrop) {
  const TrackRun run = TrackMovingFigure(20, [](int f, const Pose2D&, cv::Mat* image, cv::Mat*) {
    if (f >= 10) image->convertTo(*image, -1, 0.7);
  });
  ExpectTrackedWithin(run, 1.0f);
  for (size_t f = 0; f < run.lost.size(); ++f) {
    for (int j : body::kTrackedJoints) EXPECT_FALSE(run.lost[f][j]) << "frame " << f << " " << body::kFileNames[j];
  }
}

TEST(Tracker, OccludedJointIsReseededWithLowerConfidenceAndReacquired) {
  const int occluded = body::kLeftWrist;
  const TrackRun run = TrackMovingFigure(20, [&](int f, const Pose2D& truth, cv::Mat* image, cv::Mat*) {
    if (f >= 8 && f <= 11) {
      const cv::Point c = truth.joint_in_image_px[occluded];
      cv::rectangle(*image, cv::Rect(c.x - 14, c.y - 14, 29, 29), 90, -1);
    }
  });
  EXPECT_TRUE(run.lost[8][occluded]);
  for (int f = 8; f <= 11; ++f) {
    EXPECT_LT(run.tracked[f].confidence[occluded], 0.6f) << f;
    // The prediction keeps it close even while hidden.
    EXPECT_LT(Distance(run.tracked[f].joint_in_image_px[occluded], run.truth[f].joint_in_image_px[occluded]), 6.0f);
  }
  for (int f = 12; f < 20; ++f) {
    EXPECT_LT(Distance(run.tracked[f].joint_in_image_px[occluded], run.truth[f].joint_in_image_px[occluded]), 1.0f)
        << "after the occlusion, frame " << f;
  }
  for (int f = 0; f < 8; ++f) EXPECT_GT(run.tracked[f].confidence[occluded], 0.9f);
  ExpectTrackedWithin(run, 1.0f, occluded);
}

// Hides `joint` for frames 5-14 under a patch of still, unrelated texture (a scarf, a shadow) while the
// rest of the figure walks on, and tracks it with `with_rule` and with `without_rule` (the rule off).
// Returns the worst error of the hidden joint under each, after checking that it really was lost and that
// every other joint stayed on track.
std::pair<float, float> WorstErrorOfAHiddenJoint(int joint, int cover_px, const TrackerOptions& with_rule,
                                                 const TrackerOptions& without_rule) {
  cv::Mat cover(cover_px, cover_px, CV_8U);
  cv::RNG(5).fill(cover, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(cover, cover, cv::Size(), 1.5);
  const auto hide = [&](int f, const Pose2D& truth, cv::Mat* image, cv::Mat*) {
    if (f >= 5 && f <= 14) {
      const cv::Point c = truth.joint_in_image_px[joint];
      cover.copyTo((*image)(cv::Rect(c.x - cover_px / 2, c.y - cover_px / 2, cover_px, cover_px)));
    }
  };
  const TrackRun with = TrackMovingFigure(15, hide, with_rule);
  const TrackRun without = TrackMovingFigure(15, hide, without_rule);
  int lost_frames = 0;
  float worst_with = 0, worst_without = 0;
  for (int f = 5; f <= 14; ++f) {
    lost_frames += with.lost[f][joint];
    worst_with = std::max(worst_with, Distance(with.tracked[f].joint_in_image_px[joint],
                                               with.truth[f].joint_in_image_px[joint]));
    worst_without = std::max(worst_without, Distance(without.tracked[f].joint_in_image_px[joint],
                                                     without.truth[f].joint_in_image_px[joint]));
  }
  EXPECT_GE(lost_frames, 8) << "the patch does not hide " << body::kFileNames[joint];
  ExpectTrackedWithin(with, 1.0f, joint);
  return {worst_with, worst_without};
}

// A hidden neck moves with the shoulders (rigid_torso), where its own decaying velocity guess falls behind
// the moving figure.
TEST(Tracker, LostNeckMovesWithTheShoulders) {
  TrackerOptions rigid, velocity_only;
  velocity_only.rigid_torso = false;
  const auto [with, without] = WorstErrorOfAHiddenJoint(body::kNeck, 25, rigid, velocity_only);
  EXPECT_LT(with, 1.0f);
  EXPECT_GT(without, 3.0f);  // what the rule buys
}

// The same for a limb: a hidden elbow moves with its shoulder (limb_follows_parent).
TEST(Tracker, LostElbowMovesWithItsShoulder) {
  TrackerOptions follow, velocity_only;
  velocity_only.limb_follows_parent = false;
  const auto [with, without] = WorstErrorOfAHiddenJoint(body::kLeftElbow, 21, follow, velocity_only);
  EXPECT_LT(with, 1.0f);
  EXPECT_GT(without, 3.0f);
}

// And a hidden head with its neck (walk-perspective's lost head stayed put while the body came closer).
TEST(Tracker, LostHeadMovesWithItsNeck) {
  TrackerOptions follow, velocity_only;
  velocity_only.limb_follows_parent = false;
  const auto [with, without] = WorstErrorOfAHiddenJoint(body::kHead, 25, follow, velocity_only);
  EXPECT_LT(with, 1.0f);
  EXPECT_GT(without, 3.0f);
}

// A figure coming toward the camera grows 25 % in 80 frames (walk-perspective grows 26 % in 135). With the
// bone bounds in the first frame's pixels the limbs are held back (the ankles end up well above the feet);
// following the growth, they stay on track.
TEST(Tracker, BoneBoundsFollowAFigureGrowingInTheImage) {
  const auto no_edit = [](int, const Pose2D&, cv::Mat*, cv::Mat*) {};
  TrackerOptions fixed;
  fixed.growth_window_frames = 0;
  const Motion coming_closer{.step_px = {0.5f, 0}, .growth_per_frame = 0.25f / 80};
  const TrackRun following = TrackMovingFigure(81, no_edit, TrackerOptions{}, coming_closer);
  const TrackRun held = TrackMovingFigure(81, no_edit, fixed, coming_closer);
  float worst_following = 0, worst_held = 0;
  for (int j : body::kTrackedJoints) {
    worst_following = std::max(worst_following, Distance(following.tracked.back().joint_in_image_px[j],
                                                         following.truth.back().joint_in_image_px[j]));
    worst_held = std::max(worst_held, Distance(held.tracked.back().joint_in_image_px[j],
                                               held.truth.back().joint_in_image_px[j]));
  }
  EXPECT_LT(worst_following, 3.0f);
  EXPECT_GT(worst_held, 12.0f);  // what following buys: the worst joints, the ankles, are 17 px short
}

// Raised arms make the silhouette taller without any change of scale: the torso does not grow, so neither
// do the bounds, and an ankle that drifted down the shin is still held at its start bound.
TEST(Tracker, ATallerSilhouetteAloneDoesNotLoosenTheBounds) {
  const MovingTexture texture;
  JointTracker tracker(TrackerOptions{}, BoneLengthsPx());
  Pose2D start = RestImagePose({0, 0});
  start.joint_in_image_px[body::kRightAnkle].y += 20;
  tracker.Start(texture.Frame({0, 0}), start, FigureMask(RestImagePose({0, 0})));
  Pose2D tracked;
  for (int f = 1; f <= 20; ++f) {
    const cv::Point2f shift = kStep * static_cast<float>(f);
    cv::Mat mask = FigureMask(RestImagePose(shift));
    const cv::Point2f head = RestImagePose(shift).joint_in_image_px[body::kHead];
    cv::rectangle(mask, cv::Rect(cvRound(head.x) + 20, 0, 12, cvRound(head.y)), 255, -1);  // an arm up to the top
    tracked = tracker.Track(texture.Frame(shift), mask);
  }
  const cv::Point2f shin = tracked.joint_in_image_px[body::kRightAnkle] - tracked.joint_in_image_px[body::kRightKnee];
  EXPECT_LE(std::hypot(shin.x, shin.y), BoneLengthsPx()[body::kRightAnkle] * (1 + TrackerOptions{}.bone_slack) + 0.01f);
}

TEST(Tracker, JointOutsideTheSilhouetteIsPulledBackIn) {
  const int joint = body::kLeftElbow;
  cv::Mat last_mask;
  const TrackRun run = TrackMovingFigure(12, [&](int f, const Pose2D& truth, cv::Mat*, cv::Mat* mask) {
    if (f == 10) cv::circle(*mask, truth.joint_in_image_px[joint], 8, 0, -1);  // a hole where the elbow is
    if (f == 10) last_mask = mask->clone();
  });
  const cv::Point2f p = run.tracked[10].joint_in_image_px[joint];
  EXPECT_EQ(last_mask.at<uchar>(cvRound(p.y), cvRound(p.x)), 255);
  EXPECT_LT(Distance(p, run.truth[10].joint_in_image_px[joint]), 10.0f);
  EXPECT_LT(run.tracked[10].confidence[joint], run.tracked[9].confidence[joint]);
}

TEST(Tracker, BoneLengthLimitCatchesDrift) {
  // The right ankle starts 20 px too far from the knee (as after drifting along a textureless shin).
  const MovingTexture texture;
  JointTracker tracker(TrackerOptions{}, BoneLengthsPx());
  Pose2D start = RestImagePose({0, 0});
  start.joint_in_image_px[body::kRightAnkle].y += 20;
  tracker.Start(texture.Frame({0, 0}), start, cv::Mat());
  const Pose2D tracked = tracker.Track(texture.Frame(kStep), cv::Mat());
  const cv::Point2f d = tracked.joint_in_image_px[body::kRightAnkle] - tracked.joint_in_image_px[body::kRightKnee];
  EXPECT_LE(std::hypot(d.x, d.y), BoneLengthsPx()[body::kRightAnkle] * (1 + TrackerOptions{}.bone_slack) + 0.01f);
  EXPECT_LT(tracked.confidence[body::kRightAnkle], tracked.confidence[body::kLeftAnkle]);
  // The knee, which was right, is not moved.
  EXPECT_LT(Distance(tracked.joint_in_image_px[body::kRightKnee], RestImagePose(kStep).joint_in_image_px[body::kRightKnee]), 1.0f);
}

// The head is the best-tracked joint (face and hair have texture), so where a lost neck has drifted too far
// from it, the bone rule moves the neck back to the head, not the head down to the neck (jump's landing:
// the head was dragged ~20 px down by the neck below it).
TEST(Tracker, BoneLengthLimitMovesALostNeckNotTheHead) {
  const MovingTexture texture;
  JointTracker tracker(TrackerOptions{}, BoneLengthsPx());
  Pose2D start = RestImagePose({0, 0});
  const float drift_px = 12;
  start.joint_in_image_px[body::kNeck].y += drift_px;
  tracker.Start(texture.Frame({0, 0}), start, cv::Mat());
  // The drifted neck is hidden under a still patch (plain cloth, a scarf), so it is lost in frame 1.
  cv::Mat second = texture.Frame(kStep);
  const cv::Point neck(start.joint_in_image_px[body::kNeck] + kStep);
  cv::Mat cover(25, 25, CV_8U);
  cv::RNG(5).fill(cover, cv::RNG::UNIFORM, 0, 256);
  cover.copyTo(second(cv::Rect(neck.x - 12, neck.y - 12, 25, 25)));
  const Pose2D tracked = tracker.Track(second, cv::Mat());
  ASSERT_TRUE(tracker.lost()[body::kNeck]);
  ASSERT_FALSE(tracker.lost()[body::kHead]);
  const Pose2D truth = RestImagePose(kStep);
  EXPECT_LT(Distance(tracked.joint_in_image_px[body::kHead], truth.joint_in_image_px[body::kHead]), 1.0f);
  const cv::Point2f bone = tracked.joint_in_image_px[body::kHead] - tracked.joint_in_image_px[body::kNeck];
  EXPECT_LE(std::hypot(bone.x, bone.y), BoneLengthsPx()[body::kHead] * (1 + TrackerOptions{}.bone_slack) + 0.01f);
  // Moved back toward the truth: at most the slack's worth of the bone off, from 12 px.
  EXPECT_LT(Distance(tracked.joint_in_image_px[body::kNeck], truth.joint_in_image_px[body::kNeck]),
            BoneLengthsPx()[body::kHead] * TrackerOptions{}.bone_slack + 1.0f);
}

// Tracks one frame of an unchanged textured image (so LK keeps every joint where it started) through the
// silhouette `mask`, starting from `start`; what moves a joint is the silhouette rules alone.
Pose2D SilhouetteRulesOnly(const Pose2D& start, const cv::Mat& mask, const TrackerOptions& options) {
  const MovingTexture texture;
  JointTracker tracker(options, BoneLengthsPx());
  tracker.Start(texture.Frame({0, 0}), start, mask);
  return tracker.Track(texture.Frame({0, 0}), mask);
}

// The rest pose with the left arm hanging straight, 45 degrees out from the body (clear of the torso).
Pose2D LeftArmHanging() {
  Pose2D pose = RestImagePose({0, 0});
  auto& p = pose.joint_in_image_px;
  const auto bones = BoneLengthsPx();
  const cv::Point2f down_and_out(std::sin(0.79f), std::cos(0.79f));
  p[body::kLeftElbow] = p[body::kLeftShoulder] + down_and_out * bones[body::kLeftElbow];
  p[body::kLeftWrist] = p[body::kLeftElbow] + down_and_out * bones[body::kLeftWrist];
  return pose;
}

// From the elbow the upper arm is a thin end of the silhouette too. A wrist that slid up a hanging forearm
// to the elbow is nearer to the upper arm's end than to the hand's, and was moved there; rays near the upper arm are
// left out of the search, so it goes back to the hand.
TEST(Tracker, SlidWristGoesBackToTheHandNotUpTheUpperArm) {
  const Pose2D truth = LeftArmHanging();
  const cv::Mat mask = FigureMask(truth);
  const cv::Point2f wrist = truth.joint_in_image_px[body::kLeftWrist];
  // Slid up the forearm almost to the elbow (LK on low-texture skin).
  Pose2D slid = truth;
  const cv::Point2f elbow = truth.joint_in_image_px[body::kLeftElbow];
  slid.joint_in_image_px[body::kLeftWrist] = elbow + (wrist - elbow) * 0.05f;
  TrackerOptions skip_upper_arm, search_everywhere;
  search_everywhere.arm_upper_arm_cone_deg = 0;
  const float error_skip_px =
      Distance(SilhouetteRulesOnly(slid, mask, skip_upper_arm).joint_in_image_px[body::kLeftWrist], wrist);
  const float error_everywhere_px =
      Distance(SilhouetteRulesOnly(slid, mask, search_everywhere).joint_in_image_px[body::kLeftWrist], wrist);
  EXPECT_LT(error_skip_px, 6.0f);         // the drawn hand's round cap puts its end ~5 px past the nominal one
  EXPECT_GT(error_everywhere_px, 12.0f);  // what the rule buys
}

// A forearm pointing at the camera puts the wrist a few pixels from the elbow, in a direction that is noise.
// The extremity rule would push the wrist along it to where the silhouette ends that way (here across a
// patch of shirt beside it, as in dribble where it threw the wrist 50-65 px); a tracked wrist on such a
// short limb is left alone.
TEST(Tracker, WristOverItsElbowIsNotPushedAlongANoisyDirection) {
  Pose2D pose = RestImagePose({0, 0});
  auto& p = pose.joint_in_image_px;
  const cv::Point2f noise_direction(0.6f, -0.8f);
  p[body::kLeftWrist] = p[body::kLeftElbow] + noise_direction * 3.0f;
  cv::Mat mask = FigureMask(pose);
  // Shirt beside the foreshortened forearm: the ray along the noise direction leaves it ~45 px away.
  const cv::Point2f far_end = p[body::kLeftWrist] + noise_direction * 45.0f;
  cv::line(mask, p[body::kLeftWrist], far_end, 255, 20);
  TrackerOptions guarded, unguarded;
  unguarded.extremity_min_limb = 0;
  const float moved_guarded_px =
      Distance(SilhouetteRulesOnly(pose, mask, guarded).joint_in_image_px[body::kLeftWrist], p[body::kLeftWrist]);
  const float moved_unguarded_px =
      Distance(SilhouetteRulesOnly(pose, mask, unguarded).joint_in_image_px[body::kLeftWrist], p[body::kLeftWrist]);
  EXPECT_LT(moved_guarded_px, 1.0f);
  EXPECT_GT(moved_unguarded_px, 8.0f);  // what the guard buys
}

// Arms raised overhead drag the texture around the shoulders up (the upper arm fills the shoulder's LK
// window) while the head stays: the shoulders must not follow it up past the head. (The neck sits under
// the head's own window here, which is left still, so only the shoulders are checked.)
// The first frame with the band from just above the neck down past the shoulders moved `shift_px` (down
// positive), except under the head's own LK window. Moved down, the band is taken from that much higher up,
// so that the rows it leaves do not keep the old texture.
cv::Mat ShoulderBandMoved(const cv::Mat& first, const Pose2D& start, int shift_px) {
  const auto& p = start.joint_in_image_px;
  const int top_px = cvRound(p[body::kNeck].y) - 4, rows_px = 40;
  const int head_x_px = cvRound(p[body::kHead].x), clear_px = 8;  // the 15 px windows below
  cv::Mat image = first.clone();
  for (const cv::Range columns : {cv::Range(0, head_x_px - clear_px), cv::Range(head_x_px + clear_px, first.cols)}) {
    const int from_px = shift_px > 0 ? top_px - shift_px : top_px, to_px = shift_px > 0 ? top_px : top_px + shift_px;
    const int rows = top_px + rows_px - from_px;
    first(cv::Range(from_px, from_px + rows), columns).copyTo(image(cv::Range(to_px, to_px + rows), columns));
  }
  return image;
}

// The rest figure tracked from the plain texture through the given frames; the LK window suits this little
// figure, whose shoulders are 20 px from the head.
Pose2D TrackShoulderBand(TrackerOptions options, const std::vector<cv::Mat>& frames) {
  options.window_px = 15;
  JointTracker tracker(options, BoneLengthsPx());
  tracker.Start(MovingTexture().Frame({0, 0}), RestImagePose({0, 0}), cv::Mat());
  Pose2D out;
  for (const cv::Mat& frame : frames) out = tracker.Track(frame, cv::Mat());
  return out;
}

TEST(Tracker, ShouldersDraggedUpByTheArmsStayBelowTheHead) {
  // The band around the shoulders moved up 15 px under a still head (the shoulders sit ~20 px below it).
  const Pose2D start = RestImagePose({0, 0});
  const auto& p = start.joint_in_image_px;
  const std::vector<cv::Mat> frames = {ShoulderBandMoved(MovingTexture().Frame({0, 0}), start, -15)};
  TrackerOptions unanchored;
  unanchored.min_below_head = 0;
  const Pose2D kept = TrackShoulderBand({}, frames), dragged = TrackShoulderBand(unanchored, frames);
  EXPECT_LT(Distance(kept.joint_in_image_px[body::kHead], p[body::kHead]), 1.0f);
  for (int j : {body::kLeftShoulder, body::kRightShoulder}) {
    EXPECT_LT(Distance(kept.joint_in_image_px[j], p[j]), 1.0f) << body::kFileNames[j];
    EXPECT_GT(p[j].y - dragged.joint_in_image_px[j].y, 10.0f) << body::kFileNames[j];  // what the rule buys
    EXPECT_LT(kept.confidence[j], 1.0f) << body::kFileNames[j];
  }
}

TEST(Tracker, ShouldersDraggedDownByTheArmsStayNearTheHead) {
  // The mirror case: the band moves down 10 px a frame for three frames (an arm swinging down over the
  // shoulders), the head stays.
  const Pose2D start = RestImagePose({0, 0});
  const auto& p = start.joint_in_image_px;
  constexpr int kStepPx = 10, kFrames = 3;
  std::vector<cv::Mat> frames;
  for (int k = 1; k <= kFrames; ++k) frames.push_back(ShoulderBandMoved(MovingTexture().Frame({0, 0}), start, k * kStepPx));
  const TrackerOptions capped;
  TrackerOptions uncapped;
  uncapped.max_below_head = 0;
  const Pose2D kept = TrackShoulderBand(capped, frames), dragged = TrackShoulderBand(uncapped, frames);
  EXPECT_LT(Distance(kept.joint_in_image_px[body::kHead], p[body::kHead]), 1.0f);
  // The shoulders (the neck sits in the head's column, which the band leaves alone).
  for (int j : {body::kLeftShoulder, body::kRightShoulder}) {
    const float start_below_px = p[j].y - p[body::kHead].y;
    EXPECT_GT(dragged.joint_in_image_px[j].y - p[j].y, 0.8f * kFrames * kStepPx) << body::kFileNames[j];  // the premise
    // Held at the cap, x as tracked.
    EXPECT_NEAR(kept.joint_in_image_px[j].y - kept.joint_in_image_px[body::kHead].y,
                capped.max_below_head * start_below_px, 0.5f) << body::kFileNames[j];
    EXPECT_NEAR(kept.joint_in_image_px[j].x, p[j].x, 1.0f) << body::kFileNames[j];
    EXPECT_LT(Distance(kept.joint_in_image_px[j], p[j]), Distance(dragged.joint_in_image_px[j], p[j]) - 15)
        << body::kFileNames[j];
    EXPECT_LT(kept.confidence[j], dragged.confidence[j]) << body::kFileNames[j];
    std::printf("%s: %.1f px off with the cap, %.1f px without\n", std::string(body::kFileNames[j]).c_str(),
                Distance(kept.joint_in_image_px[j], p[j]), Distance(dragged.joint_in_image_px[j], p[j]));
  }
}

TEST(Tracker, LostHipsAreRaisedWithTheShouldersTheyFollowed) {
  // As above, with plain cloth over both hips (flat grey: lost). The lost hips follow the mean shift of the
  // tracked neck and shoulders (the torso plates), dragged part and all, and sink with them unless they
  // are raised with the shoulders' cap.
  const Pose2D start = RestImagePose({0, 0});
  const auto& p = start.joint_in_image_px;
  constexpr int kStepPx = 10, kFrames = 3;
  std::vector<cv::Mat> frames;
  for (int k = 1; k <= kFrames; ++k) {
    cv::Mat image = ShoulderBandMoved(MovingTexture().Frame({0, 0}), start, k * kStepPx);
    const cv::Point a(p[body::kRightHip]), b(p[body::kLeftHip]);
    image(cv::Rect(cv::Point(std::min(a.x, b.x) - 30, a.y - 22), cv::Point(std::max(a.x, b.x) + 31, a.y + 23)))
        .setTo(128);
    frames.push_back(image);
  }
  TrackerOptions uncapped;
  uncapped.max_below_head = 0;
  const Pose2D capped_run = TrackShoulderBand({}, frames), uncapped_run = TrackShoulderBand(uncapped, frames);
  for (int hip : {body::kLeftHip, body::kRightHip}) {
    const float sunk_px = uncapped_run.joint_in_image_px[hip].y - p[hip].y;
    const float kept_px = capped_run.joint_in_image_px[hip].y - p[hip].y;
    EXPECT_GT(sunk_px, 12.0f) << body::kFileNames[hip];  // the premise: they followed the dragged shoulders
    // The first frame's shoulders are capped only past 1.35 x: what they sank below the cap is kept.
    EXPECT_LT(std::abs(kept_px), 7.0f) << body::kFileNames[hip];
    // Raised, not moved sideways (the shoulders' x, and so the plates' shift, differ a little with the cap).
    EXPECT_NEAR(capped_run.joint_in_image_px[hip].x, uncapped_run.joint_in_image_px[hip].x, 1.0f) << body::kFileNames[hip];
    std::printf("%s: %.1f px low with the cap, %.1f px without\n", std::string(body::kFileNames[hip]).c_str(),
                kept_px, sunk_px);
  }
  // One frame: the hips are raised by the mean raise of the three tracked joints they followed (the neck,
  // in the head's column, is not dragged and counts as a raise of 0).
  const std::vector<cv::Mat> one(frames.begin(), frames.begin() + 1);
  const Pose2D capped_once = TrackShoulderBand({}, one), uncapped_once = TrackShoulderBand(uncapped, one);
  float raise_sum_px = 0;
  for (int j : {body::kNeck, body::kLeftShoulder, body::kRightShoulder}) {
    raise_sum_px += uncapped_once.joint_in_image_px[j].y - capped_once.joint_in_image_px[j].y;
  }
  ASSERT_GT(raise_sum_px, 5.0f);  // the premise: the shoulders were capped
  for (int hip : {body::kLeftHip, body::kRightHip}) {
    EXPECT_NEAR(uncapped_once.joint_in_image_px[hip].y - capped_once.joint_in_image_px[hip].y, raise_sum_px / 3, 0.2f)
        << body::kFileNames[hip];
  }
}

// Unrelated texture (a different noise) over a (2 half_px + 1)-px square around `centre`: LK and the
// appearance check lose what was there.
void CoverWithNoise(cv::Mat* image, cv::Point centre, int seed, int half_px = 10) {
  const int side = 2 * half_px + 1;
  cv::Mat cover(side, side, CV_8U);
  cv::RNG(seed).fill(cover, cv::RNG::UNIFORM, 0, 256);
  cover.copyTo((*image)(cv::Rect(centre.x - half_px, centre.y - half_px, side, side)));
}

// The ankle's height above the sole in the test figure (the tracker's end length at growth 1).
const float kAnkleHeightPx = static_cast<float>(anthropometry::kAnkle * kHeight * kPixelsPerMetre);

// x on the line through a and b at height y.
float XOnLineAt(cv::Point2f a, cv::Point2f b, float y) { return a.x + (b.x - a.x) * (y - a.y) / (b.y - a.y); }

// The left ankle has followed the right leg onto its lower shin, 26 px up (out of the right ankle's LK
// window, so that the cover hides the left alone), and is covered in the next frame, so that it is lost
// there while the right ankle is tracked. Starts `tracker` on `first` (with that left ankle) and returns
// its pose for the next frame, the figure moved by kStep, seen through `next_mask`.
Pose2D TrackLeftAnkleLostOnTheRightShin(const Pose2D& first, const cv::Mat& next_mask, JointTracker* tracker) {
  const MovingTexture texture;
  Pose2D start = first;
  start.joint_in_image_px[body::kLeftAnkle] = start.joint_in_image_px[body::kRightAnkle] + cv::Point2f(0, -26);
  cv::Mat next = texture.Frame(kStep);
  CoverWithNoise(&next, cv::Point(start.joint_in_image_px[body::kLeftAnkle] + kStep), 5);
  tracker->Start(texture.Frame({0, 0}), start, FigureMask(first));
  return tracker->Track(next, next_mask);
}

// The left knee started at `knee_start` (the rest of `first` as it is) and covered in the next frame, the
// figure moved by kStep and seen through `next_mask`, so that it is lost there while its hip and ankle are
// tracked (asserted). Returns the next frame's pose.
Pose2D TrackLeftKneeLostAt(const Pose2D& first, const cv::Mat& first_mask, cv::Point2f knee_start,
                           const cv::Mat& next_mask, const TrackerOptions& options, int cover_half_px = 10) {
  const MovingTexture texture;
  Pose2D start = first;
  start.joint_in_image_px[body::kLeftKnee] = knee_start;
  cv::Mat next = texture.Frame(kStep);
  CoverWithNoise(&next, cv::Point(knee_start + kStep), 7, cover_half_px);
  JointTracker tracker(options, BoneLengthsPx());
  tracker.Start(texture.Frame({0, 0}), start, first_mask);
  const Pose2D out = tracker.Track(next, next_mask);
  EXPECT_TRUE(tracker.lost()[body::kLeftKnee]);  // the premises
  EXPECT_FALSE(tracker.lost()[body::kLeftAnkle]);
  EXPECT_FALSE(tracker.lost()[body::kLeftHip]);
  return out;
}

// The left ankle has followed the right leg (the legs crossed in a side view) onto its lower shin, and is
// lost there in the next frame while the right ankle is tracked and the silhouette shows two separate
// feet: it goes to the empty one.
TEST(Tracker, AnAnkleOnTheOtherLegGoesToTheEmptyFoot) {
  const Pose2D truth = RestImagePose(kStep);
  const cv::Point2f right_ankle = truth.joint_in_image_px[body::kRightAnkle];
  const auto track = [&](const TrackerOptions& options) {
    JointTracker tracker(options, BoneLengthsPx());
    const Pose2D out = TrackLeftAnkleLostOnTheRightShin(RestImagePose({0, 0}), FigureMask(truth), &tracker);
    EXPECT_LT(Distance(out.joint_in_image_px[body::kRightAnkle], right_ankle), 1.5f);  // the tracked one stays
    return out.joint_in_image_px[body::kLeftAnkle];
  };
  TrackerOptions without;
  without.two_feet = false;
  const float feet_apart_px = Distance(truth.joint_in_image_px[body::kLeftAnkle], right_ankle);
  ASSERT_GT(feet_apart_px, 15.0f);
  EXPECT_LT(Distance(track(TrackerOptions{}), truth.joint_in_image_px[body::kLeftAnkle]), 4.0f);
  EXPECT_GT(Distance(track(without), truth.joint_in_image_px[body::kLeftAnkle]), 20.0f);  // still on the right leg
}

// Seen from the side, a foot reaches ahead of its ankle: here each sole runs 24 px ahead of the shin, so the
// middle of the sole is over 7 px ahead of the ankle. The left ankle, on the right leg and lost, goes onto the
// empty foot's shin axis.
TEST(Tracker, AnAnkleSentToTheEmptyFootSitsOverItsShinNotMidSole) {
  const Pose2D truth = RestImagePose(kStep);
  cv::Mat mask = FigureMask(truth);
  const cv::Rect extent = cv::boundingRect(mask);
  const cv::Point2f left_ankle = truth.joint_in_image_px[body::kLeftAnkle];
  for (int ankle : {body::kLeftAnkle, body::kRightAnkle}) {
    const cv::Point2f a = truth.joint_in_image_px[ankle];
    cv::rectangle(mask, cv::Point(cvRound(a.x) - 6, extent.br().y - 7), cv::Point(cvRound(a.x) + 24, extent.br().y - 1),
                  255, cv::FILLED);
  }
  // The premise: the middle of the left foot's bottom row is well ahead of the ankle.
  int sum_x = 0, n = 0;
  for (int x = cvRound(left_ankle.x) - 8; x <= cvRound(left_ankle.x) + 30; ++x) {  // this foot alone
    if (mask.at<uchar>(extent.br().y - 1, x)) sum_x += x, ++n;
  }
  ASSERT_GT(n, 0);
  ASSERT_GT(static_cast<float>(sum_x) / static_cast<float>(n) - left_ankle.x, 7.0f);
  JointTracker tracker(TrackerOptions{}, BoneLengthsPx());
  const Pose2D out = TrackLeftAnkleLostOnTheRightShin(RestImagePose({0, 0}), mask, &tracker);
  EXPECT_NEAR(out.joint_in_image_px[body::kLeftAnkle].x, left_ankle.x, 2.0f);
  EXPECT_LT(Distance(out.joint_in_image_px[body::kLeftAnkle], left_ankle), 4.0f);
}

// The empty foot's shank inclined 35 degrees (its ankle out from under the knee), its sole 24 px ahead: the
// ankle goes onto the shank's axis. The rule takes the middles of the blob's rows two and three ankle
// heights above its lowest row (14 and 20 px up; in this figure the lower one is in the ankle's round line
// cap) and extrapolates the line through them down to an ankle's height above that row, which is 6 px below
// the true ankle (the cap again). The bone rule then pulls the ankle toward its knee, along the line to it:
// that keeps its angle off the shank's axis and scales its distance from the axis by about 0.9 (45.2 /
// 50 px). So the test asserts the distance from the axis; the height, which the bone rule sets, is not
// checked, and a placement within about 2.5 degrees of the axis would pass.
TEST(Tracker, AnAnkleSentToAnInclinedShinSitsOnItsAxisExtrapolated) {
  Pose2D truth = RestImagePose(kStep);
  auto& t = truth.joint_in_image_px;
  const float shank_px = BoneLengthsPx()[body::kLeftAnkle], tilt = 35 * static_cast<float>(M_PI) / 180;
  const float outward = t[body::kLeftHip].x > t[body::kRightHip].x ? 1.0f : -1.0f;  // away from the right leg
  t[body::kLeftAnkle] = t[body::kLeftKnee] + shank_px * cv::Point2f(outward * std::sin(tilt), std::cos(tilt));
  cv::Mat mask = FigureMask(truth);
  const cv::Point2f knee = t[body::kLeftKnee], left_ankle = t[body::kLeftAnkle];
  // Each foot's lowest row (its own: the inclined leg's is higher), and a sole from there reaching ahead.
  const auto lowest_row = [&](float x) {
    for (int y = mask.rows - 1; y >= 0; --y) {
      if (mask.at<uchar>(y, cvRound(x))) return y;
    }
    return -1;
  };
  for (int ankle : {body::kLeftAnkle, body::kRightAnkle}) {
    const cv::Point2f a = t[ankle];
    const int sole = lowest_row(a.x);
    cv::rectangle(mask, cv::Point(cvRound(a.x) - 6, sole - 6), cv::Point(cvRound(a.x) + 24, sole), 255, cv::FILLED);
  }
  // Distance from the left shank's axis (the knee -> ankle line).
  const cv::Point2f axis = (left_ankle - knee) / shank_px;
  const auto off_axis_px = [&](cv::Point2f q) { return std::abs((q - knee).cross(axis)); };
  JointTracker tracker(TrackerOptions{}, BoneLengthsPx());
  const Pose2D out = TrackLeftAnkleLostOnTheRightShin(RestImagePose({0, 0}), mask, &tracker);
  const cv::Point2f placed = out.joint_in_image_px[body::kLeftAnkle];
  std::printf("ankle on an inclined shin: %.1f px off its axis, %.1f px from the ankle\n", off_axis_px(placed),
              Distance(placed, left_ankle));
  // 0.9 px. Measured by editing the rule: the lower row's middle alone ends 4.2 px off the axis, the upper
  // row's 7.2 px, the middle of the sole 3.5 px.
  EXPECT_LT(off_axis_px(placed), 2.0f);
  EXPECT_LT(Distance(placed, left_ankle), 4.0f);
  EXPECT_FALSE(tracker.lost()[body::kLeftAnkle]);  // placed: counts as tracked
}

// With too little shin in the band (here both shins are cut off 2.5 ankle heights above the soles, so the
// blob has no row three ankle heights up), the ankle goes over the middle of the empty foot's lowest row:
// the fallback. The soles are centred under the ankles, so this checks that the fallback places the ankle
// (a rule that gave up here would leave it on the other leg), not which x it takes. Nor its height: the
// bone rule then lifts it toward its knee (the figure's round line caps put the sole 6 px low).
TEST(Tracker, AnAnkleSentToAFootWithTooLittleShinIsStillPlaced) {
  const Pose2D truth = RestImagePose(kStep);
  const auto& t = truth.joint_in_image_px;
  cv::Mat mask = FigureMask(truth);
  const int sole = cv::boundingRect(mask).br().y - 1;
  for (int ankle : {body::kLeftAnkle, body::kRightAnkle}) {
    // From 8 px below the knee (the leg line's round cap) down to the cut, across the 12-px leg.
    const int x = cvRound(t[ankle].x), cut = sole - cvRound(2.5f * kAnkleHeightPx);
    cv::rectangle(mask, cv::Point(x - 10, cvRound(t[body::kParents[ankle]].y) + 8), cv::Point(x + 10, cut), 0,
                  cv::FILLED);
  }
  // The premise: the left foot has pixels on its lowest row and none three ankle heights up.
  float sum_x = 0;
  int n = 0, above = 0;
  for (int x = cvRound(t[body::kLeftAnkle].x) - 10; x <= cvRound(t[body::kLeftAnkle].x) + 10; ++x) {
    if (mask.at<uchar>(sole, x)) sum_x += static_cast<float>(x), ++n;
    above += mask.at<uchar>(sole - cvRound(3 * kAnkleHeightPx), x) != 0;
  }
  ASSERT_GT(n, 0);
  ASSERT_EQ(above, 0);
  JointTracker tracker(TrackerOptions{}, BoneLengthsPx());
  const Pose2D out = TrackLeftAnkleLostOnTheRightShin(RestImagePose({0, 0}), mask, &tracker);
  std::printf("ankle over a foot with too little shin: %.1f px from the ankle\n",
              Distance(out.joint_in_image_px[body::kLeftAnkle], t[body::kLeftAnkle]));
  EXPECT_NEAR(out.joint_in_image_px[body::kLeftAnkle].x, sum_x / static_cast<float>(n), 1.0f);
  EXPECT_LT(Distance(out.joint_in_image_px[body::kLeftAnkle], t[body::kLeftAnkle]), 4.0f);
  EXPECT_FALSE(tracker.lost()[body::kLeftAnkle]);  // placed: counts as tracked
  EXPECT_LT(Distance(out.joint_in_image_px[body::kRightAnkle], t[body::kRightAnkle]), 1.5f);  // the other stays
}

// Both ankles on the right foot, at a tie in when they were lost (both lost in this frame, or neither since
// the start): the one whose confidence is under half the other's has followed the other leg and goes to
// the empty foot. At equal confidences, or two too low to mean anything, the knees say which: the left
// knee is over the empty (left) foot. With both knees between the feet, nothing says which, and both stay.
TEST(Tracker, OfTwoAnklesOnOneFootTheLessConfidentGoesToTheEmptyOne) {
  const MovingTexture texture;
  const Pose2D truth = RestImagePose(kStep);
  const cv::Point2f left_ankle = truth.joint_in_image_px[body::kLeftAnkle];
  const auto track = [&](float left_confidence, float right_confidence, bool covered = true, bool knees_between = false) {
    Pose2D start = RestImagePose({0, 0});
    start.joint_in_image_px[body::kLeftAnkle] = start.joint_in_image_px[body::kRightAnkle] + cv::Point2f(0, -26);
    if (knees_between) {  // both at the middle: a pairing by knees ties
      const float middle_x = 0.5f * (start.joint_in_image_px[body::kLeftKnee].x + start.joint_in_image_px[body::kRightKnee].x);
      start.joint_in_image_px[body::kLeftKnee].x = start.joint_in_image_px[body::kRightKnee].x = middle_x;
    }
    start.confidence[body::kLeftAnkle] = left_confidence;
    start.confidence[body::kRightAnkle] = right_confidence;
    cv::Mat next = texture.Frame(kStep);
    if (covered) {
      CoverWithNoise(&next, cv::Point(start.joint_in_image_px[body::kLeftAnkle] + kStep), 5);
      CoverWithNoise(&next, cv::Point(start.joint_in_image_px[body::kRightAnkle] + kStep), 6);
    }
    JointTracker tracker(TrackerOptions{}, BoneLengthsPx());
    tracker.Start(texture.Frame({0, 0}), start, FigureMask(RestImagePose({0, 0})));
    const Pose2D out = tracker.Track(next, FigureMask(truth));
    // The premise: the right ankle was lost (covered) or tracked (not) as asked, and stays on its foot. Had
    // the left not been lost with it, the right, lost more recently, would have gone to the left foot.
    EXPECT_EQ(tracker.lost()[body::kRightAnkle], covered);
    EXPECT_GT(Distance(out.joint_in_image_px[body::kRightAnkle], left_ankle), 20.0f);
    return Distance(out.joint_in_image_px[body::kLeftAnkle], left_ankle);
  };
  EXPECT_LT(track(0.3f, 1.0f), 4.0f);         // lost: 0.15 against 0.5
  EXPECT_LT(track(0.2f, 1.0f, false), 4.0f);  // tracked since the start: 0.4 against 1
  EXPECT_LT(track(1.0f, 1.0f), 4.0f);         // equal: the knees
  EXPECT_LT(track(0.02f, 0.08f), 4.0f);       // 0.01 against 0.04, under feet_tie_min_confidence: the knees
  EXPECT_GT(track(1.0f, 1.0f, true, true), 20.0f);      // equal, knees between the feet: still on the right leg
  EXPECT_GT(track(0.02f, 0.08f, true, true), 20.0f);
  EXPECT_LT(track(0.3f, 1.0f, true, true), 4.0f);       // confidence decides before the knees
}

// The left knee has followed the right leg (the legs crossed in a side view) and is lost there, while its
// hip and ankle are tracked on their own leg: it moves sideways back onto the line between them.
TEST(Tracker, ALostKneeOnTheOtherLegGoesBackOntoItsOwn) {
  const Pose2D first = RestImagePose({0, 0}), truth = RestImagePose(kStep);
  const cv::Point2f left_knee = truth.joint_in_image_px[body::kLeftKnee];
  {
    const cv::Point2f knee_start = first.joint_in_image_px[body::kRightKnee] + cv::Point2f(2, 0);
    // The premise: farther off its own leg's (vertical) line than knee_max_off_leg x the shank.
    ASSERT_GT(std::abs(knee_start.x - first.joint_in_image_px[body::kLeftHip].x),
              TrackerOptions{}.knee_max_off_leg * BoneLengthsPx()[body::kLeftAnkle]);
    const auto track = [&](const TrackerOptions& options) {
      return TrackLeftKneeLostAt(first, FigureMask(first), knee_start, FigureMask(truth), options)
          .joint_in_image_px[body::kLeftKnee];
    };
    TrackerOptions without;
    without.knee_max_off_leg = 0;
    const cv::Point2f with_rule = track(TrackerOptions{}), without_rule = track(without);
    std::printf("lost left knee: x %.1f px off with the rule, %.1f px without\n", with_rule.x - left_knee.x,
                without_rule.x - left_knee.x);
    EXPECT_NEAR(with_rule.x, left_knee.x, 2.0f);
    // Without it the bone rule only pulls it part of the way (the thigh bound from the left hip).
    EXPECT_GT(std::abs(without_rule.x - left_knee.x), 4.0f);
  }
}

// The left leg inclined (its ankle 20 px out), the lost left knee on the right one: it moves onto the line
// from its hip to its ankle at its own height, not under the hip. A lost knee nearer that line than
// knee_max_off_leg x the shank (started 0.3 of a shank off, in a leg widened outward so that the silhouette
// rule leaves it there, which the rule sees at 0.29 square to the line) is left where the other rules put it
// (the bone rule's thigh clamp ends it 0.23 off). This pins the threshold between about 0.29 and 0.94 of
// a shank (the first case's knee), 0.58 to 1.9 x the default.
TEST(Tracker, ALostKneeGoesOntoItsInclinedLegAndOnlyWhenFarOffIt) {
  const Pose2D rest_pose = RestImagePose({0, 0});
  const auto& rest = rest_pose.joint_in_image_px;
  const float outward = rest[body::kLeftHip].x > rest[body::kRightHip].x ? 1.0f : -1.0f;  // away from the right leg
  const auto inclined = [&](cv::Point2f shift) {
    Pose2D pose = RestImagePose(shift);
    auto& p = pose.joint_in_image_px;
    p[body::kLeftAnkle].x += outward * 20;
    p[body::kLeftKnee].x = XOnLineAt(p[body::kLeftHip], p[body::kLeftAnkle], p[body::kLeftKnee].y);
    return pose;
  };
  const Pose2D first = inclined({0, 0}), truth = inclined(kStep);
  const float shank_px = BoneLengthsPx()[body::kLeftAnkle];
  // The left leg's silhouette widened outward to 16 px from its axis (a 12-px stroke 10 px out; the figure's
  // legs reach 6 px each side).
  const auto mask_of = [&](const Pose2D& pose, bool wide) {
    cv::Mat mask = FigureMask(pose);
    const auto& p = pose.joint_in_image_px;
    const cv::Point2f out(outward * 10, 0);
    if (wide) cv::line(mask, p[body::kLeftHip] + out, p[body::kLeftAnkle] + out, 255, 12);
    return mask;
  };
  // Tracks one frame with the lost left knee started at `knee_start`; its x, and the x of its hip -> ankle
  // line at its height.
  const auto track = [&](cv::Point2f knee_start, const TrackerOptions& options, bool wide = false,
                         int cover_half_px = 10) {
    const Pose2D out =
        TrackLeftKneeLostAt(first, mask_of(first, wide), knee_start, mask_of(truth, wide), options, cover_half_px);
    const auto& p = out.joint_in_image_px;
    return std::pair{p[body::kLeftKnee].x, XOnLineAt(p[body::kLeftHip], p[body::kLeftAnkle], p[body::kLeftKnee].y)};
  };
  TrackerOptions without;
  without.knee_max_off_leg = 0;
  {
    const cv::Point2f on_the_other_leg = first.joint_in_image_px[body::kRightKnee] + cv::Point2f(2, 0);
    const auto [with_x, line_x] = track(on_the_other_leg, TrackerOptions{});
    const float hip_x = truth.joint_in_image_px[body::kLeftHip].x;
    ASSERT_GT(std::abs(line_x - hip_x), 5.0f);  // the premise: the slope matters
    EXPECT_NEAR(with_x, line_x, 0.25f);  // nothing after the rule moves it (both its bones are within bounds)
    EXPECT_GT(std::abs(track(on_the_other_leg, without).first - line_x), 4.0f);
  }
  {
    const double threshold = TrackerOptions{}.knee_max_off_leg;
    const cv::Point2f near_its_leg =
        first.joint_in_image_px[body::kLeftKnee] + cv::Point2f(outward * 0.6f * static_cast<float>(threshold) * shank_px, 0);
    // Here the cover must lose the knee: not re-found by appearance, nor kept as a doubtful round trip, nor
    // seen past by a coarse level (its LK window reaches the uncovered leg).
    TrackerOptions strict;
    strict.reacquire_ncc = 1;
    strict.max_forward_backward_doubtful_px = 0;
    strict.pyramid_levels = 0;
    TrackerOptions strict_without = strict;
    strict_without.knee_max_off_leg = 0;
    const auto [without_x, line_x] = track(near_its_leg, strict_without, true, 16);
    // The premise, after the bone rule: it ends well off the line (0.23 of a shank), and under the threshold
    // (the leg is nearly vertical, so x off is nearly the distance off).
    const float off_shanks = std::abs(without_x - line_x) / shank_px;
    std::printf("lost knee near its leg: %.2f of a shank off its line\n", off_shanks);
    ASSERT_GT(off_shanks, 0.2f);
    ASSERT_LT(off_shanks, threshold);
    EXPECT_FLOAT_EQ(track(near_its_leg, strict, true, 16).first, without_x);
  }
}

// A crouch: the hips dropped 0.7 of a thigh, the thighs pointing at the camera (knees 0.3 of a thigh below
// the hips), the shanks upright. The tracker starts with the left knee sunk to its ankle's level, on the
// toe, as a lost knee that followed the dropping hips (jump's landing), and unrelated texture covers that
// spot, so it is lost: with the rule it is raised above the ankle, without it it stays on the foot.
TEST(Tracker, ALostKneeIsNotLeftBelowItsAnkle) {
  const MovingTexture texture;
  const std::array<float, body::kJointCount> bone_px = BoneLengthsPx();
  const auto crouch = [&](cv::Point2f shift) {
    Pose2D pose = RestImagePose(shift);
    auto& p = pose.joint_in_image_px;
    for (int ankle : {body::kLeftAnkle, body::kRightAnkle}) {
      const int knee = body::kParents[ankle], hip = body::kParents[knee];
      p[hip].y += 0.7f * bone_px[knee];
      p[knee] = p[hip] + cv::Point2f(0, 0.3f * bone_px[knee]);
    }
    return pose;
  };
  const Pose2D first = crouch({0, 0}), truth = crouch(kStep);
  const int knee = body::kLeftKnee, ankle = body::kLeftAnkle;
  // The toe, 30 px out from the ankle (away from the other leg) and level with it: the sunk knee starts
  // there, clear of the ankle's LK window (31 px), so that the cover below hides the knee alone. A boot
  // shaft above the toe keeps the raised knee inside the silhouette, so the silhouette rule leaves it.
  const cv::Point2f toe_offset(30, 0), shaft(0, -0.6f * bone_px[ankle]);
  const auto mask_of = [&](const Pose2D& pose) {
    cv::Mat mask = FigureMask(pose);
    const cv::Point2f toe = pose.joint_in_image_px[ankle] + toe_offset;
    cv::line(mask, pose.joint_in_image_px[ankle], toe, 255, 12), cv::line(mask, toe, toe + shaft, 255, 12);
    return mask;
  };
  Pose2D start = first;
  start.joint_in_image_px[knee] = first.joint_in_image_px[ankle] + toe_offset;
  // The hip sank with it (0.8 of a thigh), so the bone bound from the hip does not lift the knee by itself.
  start.joint_in_image_px[body::kLeftHip].y += 0.8f * bone_px[knee];
  ASSERT_LT(Distance(start.joint_in_image_px[body::kLeftHip], start.joint_in_image_px[knee]), 0.95f * bone_px[knee]);
  // Unrelated texture over the toe in the next frame.
  const cv::Mat image0 = texture.Frame({0, 0});
  cv::Mat next = texture.Frame(kStep), cover(27, 27, CV_8U);
  cv::RNG(9).fill(cover, cv::RNG::UNIFORM, 0, 256);
  const cv::Point c(start.joint_in_image_px[knee] + kStep);
  cover.copyTo(next(cv::Rect(c.x - 13, c.y - 13, 27, 27)));
  const auto track = [&](const TrackerOptions& options) {
    JointTracker tracker(options, bone_px);
    tracker.Start(image0, start, mask_of(first));
    const Pose2D out = tracker.Track(next, mask_of(truth));
    EXPECT_TRUE(tracker.lost()[knee]);  // the premise
    EXPECT_FALSE(tracker.lost()[ankle]);
    return out.joint_in_image_px[knee];
  };
  TrackerOptions with;
  // The covered knee must end lost: not re-found by appearance (the blurred texture has look-alikes up the
  // shin), nor kept as a doubtful round trip.
  with.reacquire_ncc = 1;
  with.max_forward_backward_doubtful_px = 0;
  with.pyramid_levels = 0;  // a coarse level would see past the cover
  // The knee on the toe is 30 px off its leg's line, so the rule for knees on the other leg would move it
  // sideways too: this test is about the raise alone.
  with.knee_max_off_leg = 0;
  TrackerOptions without = with;
  without.knee_min_rise = 0;
  const cv::Point2f raised = track(with), sunk = track(without);
  const cv::Point2f ankle_px = truth.joint_in_image_px[ankle], knee_px = truth.joint_in_image_px[knee];
  EXPECT_LE(raised.y, ankle_px.y - 0.4f * bone_px[ankle] + 0.5f);
  EXPECT_GT(sunk.y, ankle_px.y - 0.1f * bone_px[ankle]);  // without the rule: still at the ankle's level
  EXPECT_NEAR(raised.x, sunk.x, 0.5f);  // y alone is moved
  EXPECT_LT(Distance(raised, knee_px), Distance(sunk, knee_px) - 8);
  std::printf("lost knee %.1f px off with the rule, %.1f px without\n", Distance(raised, knee_px),
              Distance(sunk, knee_px));
}

TEST(Tracker, LostHipsFollowTheirThighs) {
  // The legs close as in jump's take-off: from frame 3 on, each hip moves 1 px a frame toward the other
  // while the knees hold their stance, and plain cloth over the hips (flat grey) loses both. The lost hips
  // then follow the shoulders, which keep their width; only the thighs' silhouette shows where they went.
  const MovingTexture texture;
  constexpr int kFrames = 14, kCloseFrom = 3;
  const auto pose_at = [](int f) {
    Pose2D pose = RestImagePose(kStep * static_cast<float>(f));
    const float in_px = static_cast<float>(std::max(0, f - kCloseFrom + 1));
    pose.joint_in_image_px[body::kLeftHip].x += pose.joint_in_image_px[body::kLeftHip].x <
                                                        pose.joint_in_image_px[body::kRightHip].x ? in_px : -in_px;
    pose.joint_in_image_px[body::kRightHip].x += pose.joint_in_image_px[body::kRightHip].x <
                                                         pose.joint_in_image_px[body::kLeftHip].x ? in_px : -in_px;
    return pose;
  };
  // Each thigh's silhouette runs 8 px further out than the joint line (the hip joint of many rigs sits
  // inside the thigh's outline), so the hips sit 4 px inside their axes, which the rule must learn.
  constexpr float kOutwardPx = 8;
  const auto mask_of = [](const Pose2D& pose) {
    cv::Mat mask = FigureMask(pose);
    const auto& p = pose.joint_in_image_px;
    for (int knee : {body::kLeftKnee, body::kRightKnee}) {
      const int hip = body::kParents[knee], other_hip = knee == body::kLeftKnee ? body::kRightHip : body::kLeftHip;
      const cv::Point2f out(p[hip].x > p[other_hip].x ? kOutwardPx : -kOutwardPx, 0);
      cv::line(mask, p[hip] + out, p[knee] + out, 255, 12);
    }
    return mask;
  };
  const auto track = [&](const TrackerOptions& options, std::vector<std::array<bool, body::kJointCount>>* lost) {
    JointTracker tracker(options, BoneLengthsPx());
    Pose2D out;
    for (int f = 0; f < kFrames; ++f) {
      const Pose2D truth = pose_at(f);
      cv::Mat image = texture.Frame(kStep * static_cast<float>(f));
      if (f >= kCloseFrom) {  // one patch over both hips, wider than the LK window about each (15 px) and the drift
        const cv::Point a(truth.joint_in_image_px[body::kRightHip]), b(truth.joint_in_image_px[body::kLeftHip]);
        image(cv::Rect(cv::Point(std::min(a.x, b.x) - 30, a.y - 22), cv::Point(std::max(a.x, b.x) + 31, a.y + 23)))
            .setTo(128);
      }
      if (f == 0) {
        tracker.Start(image, truth, mask_of(truth));
        out = truth;
      } else {
        out = tracker.Track(image, mask_of(truth));
      }
      if (lost) lost->push_back(tracker.lost());
    }
    return out;
  };
  TrackerOptions without;
  without.thigh_max_width = 0;
  std::vector<std::array<bool, body::kJointCount>> lost;
  const Pose2D with_rule = track({}, &lost), without_rule = track(without, nullptr);
  const Pose2D truth = pose_at(kFrames - 1);
  // The premise: the hips lost while covered, the knees tracked throughout.
  for (int f = kCloseFrom + 1; f < kFrames; ++f) {
    EXPECT_TRUE(lost[f][body::kLeftHip] && lost[f][body::kRightHip]) << "frame " << f;
    EXPECT_FALSE(lost[f][body::kLeftKnee] || lost[f][body::kRightKnee]) << "frame " << f;
  }
  for (int hip : {body::kLeftHip, body::kRightHip}) {
    const float with_px = Distance(with_rule.joint_in_image_px[hip], truth.joint_in_image_px[hip]);
    const float without_px = Distance(without_rule.joint_in_image_px[hip], truth.joint_in_image_px[hip]);
    EXPECT_LT(with_px, 2.0f) << body::kFileNames[hip];  // on the axis itself it would be 4 px off
    // Without it they keep about the shoulders' width: 11 px out, or 7 where the silhouette rule pulls one
    // into the torso's box.
    EXPECT_GT(without_px, 5.0f) << body::kFileNames[hip];
    std::printf("%s: %.1f px off with the thigh rule, %.1f px without\n", std::string(body::kFileNames[hip]).c_str(),
                with_px, without_px);
  }
}

TEST(Tracker, LostHipsAreNotMovedOntoLegsSideBySide) {
  // Legs together (byebye): each thigh's run also holds the other, and is no wider than one thigh may be,
  // so only the other-leg test tells. The lost hips are left where the torso put them, not drawn together
  // onto the middle of both legs.
  const MovingTexture texture;
  constexpr int kFrames = 8, kCoverFrom = 2;
  constexpr float kHalfGapPx = 5;  // each leg's line this far from the middle: 12 px lines make one run
  const auto pose_at = [](int f) {
    Pose2D pose = RestImagePose(kStep * static_cast<float>(f));
    auto& p = pose.joint_in_image_px;
    const float middle = 0.5f * (p[body::kLeftHip].x + p[body::kRightHip].x);
    for (int j : {body::kLeftHip, body::kLeftKnee, body::kLeftAnkle, body::kRightHip, body::kRightKnee, body::kRightAnkle}) {
      p[j].x = middle + (p[j].x > middle ? kHalfGapPx : -kHalfGapPx);
    }
    return pose;
  };
  const auto track = [&](const TrackerOptions& options) {
    JointTracker tracker(options, BoneLengthsPx());
    Pose2D out;
    for (int f = 0; f < kFrames; ++f) {
      const Pose2D truth = pose_at(f);
      cv::Mat image = texture.Frame(kStep * static_cast<float>(f));
      if (f >= kCoverFrom) {
        const cv::Point c(truth.joint_in_image_px[body::kRightHip]);
        image(cv::Rect(c - cv::Point(30, 22), c + cv::Point(31 + 2 * kHalfGapPx, 23))).setTo(128);
      }
      if (f == 0) {
        tracker.Start(image, truth, FigureMask(truth));
        out = truth;
      } else {
        out = tracker.Track(image, FigureMask(truth));
      }
      if (f > kCoverFrom) {  // the premise: both hips lost, both knees tracked (so the rule does look)
        EXPECT_TRUE(tracker.lost()[body::kLeftHip] && tracker.lost()[body::kRightHip]) << f;
        EXPECT_FALSE(tracker.lost()[body::kLeftKnee] || tracker.lost()[body::kRightKnee]) << f;
      }
    }
    return out;
  };
  TrackerOptions without;
  without.thigh_max_width = 0;
  const Pose2D with_rule = track({}), without_rule = track(without);
  for (int hip : {body::kLeftHip, body::kRightHip}) {
    EXPECT_LT(Distance(with_rule.joint_in_image_px[hip], without_rule.joint_in_image_px[hip]), 0.01f)
        << body::kFileNames[hip];
    EXPECT_EQ(with_rule.confidence[hip], without_rule.confidence[hip]) << body::kFileNames[hip];  // not fired
  }
  // The premise: mid-thigh, one run holds both legs and is narrower than the width bound.
  const Pose2D last = pose_at(kFrames - 1);
  const cv::Mat mask = FigureMask(last);
  const auto& p = last.joint_in_image_px;
  const int y = cvRound(0.5f * (p[body::kLeftHip].y + p[body::kLeftKnee].y)), x0 = cvRound(p[body::kLeftKnee].x);
  int left = x0, right = x0;
  while (mask.at<uchar>(y, left - 1)) --left;
  while (mask.at<uchar>(y, right + 1)) ++right;
  EXPECT_LT(right - left + 1, TrackerOptions{}.thigh_max_width * kHeight * kPixelsPerMetre * 0.9);
  EXPECT_LE(left, cvRound(p[body::kRightKnee].x));
  EXPECT_GE(right, cvRound(p[body::kRightKnee].x));
}

// The rest figure moving right `step_px` a frame under plain cloth (flat grey from frame 1, across the image
// by default from above the neck down to the hips' row + 23 px: over the torso and arms, so that the neck,
// shoulders and hips are lost and no plate has a tracked joint to follow, unless PlainCloth keeps one; or
// over PlainCloth's rectangles).
// pose_at(f) is the truth before the shift; the silhouette is FigureMask's plus a torso box from the
// shoulders' row to the hips', band_half_px(f) either side of the shoulders' middle (+ box_offset_px), wider
// than what FigureMask draws there. The grey patch and the box move with the figure.
struct TorsoRun {
  Pose2D tracked, truth;
  std::vector<std::array<bool, body::kJointCount>> lost;
  cv::Mat last_mask;
};
struct PlainCloth {
  float step_px = 1;
  std::optional<float> cover_top_y_px, cover_bottom_y_px;  // image rows; unset: the defaults above
  // Instead of rows, these rectangles (start-frame pixels, moving with the figure) when not empty.
  std::vector<cv::Rect> cover_rects_px;
  // A joint kept tracked: the start frame's texture around it (tracked_patch_half_px either side) is drawn
  // over the cloth at its true place in every frame, so that LK follows it through the turn. -1: none.
  int tracked_joint = -1;
  int tracked_patch_half_px = 8;
  // The torso box's centre this far right of the shoulders' middle (a torso not centred between the shoulder
  // joints: a loose shirt, a bag).
  float box_offset_px = 0;
};
template <typename PoseAt, typename BandHalf>
TorsoRun TrackTorsoUnderPlainCloth(const TrackerOptions& options, int frames, PoseAt pose_at, BandHalf band_half_px,
                                   PlainCloth cloth = {}) {
  const MovingTexture texture;
  const Pose2D front = RestImagePose({0, 0});
  const auto& q = front.joint_in_image_px;
  const int cover_top_y_px = cvRound(cloth.cover_top_y_px.value_or(q[body::kNeck].y - 16));
  const int cover_bottom_y_px = cvRound(cloth.cover_bottom_y_px.value_or(q[body::kLeftHip].y + 23));
  JointTracker tracker(options, BoneLengthsPx());
  TorsoRun run;
  cv::Mat first_image;
  std::array<cv::Point2f, body::kJointCount> start_truth;
  for (int f = 0; f < frames; ++f) {
    const cv::Point2f shift(cloth.step_px * static_cast<float>(f), 0);
    Pose2D truth = pose_at(f);
    for (auto& point : truth.joint_in_image_px) point += shift;
    cv::Mat image = texture.Frame(shift), mask = FigureMask(truth);
    // The box is centred on the shoulders, + box_offset_px (a neck off their middle is a head held to one side).
    const auto& t = truth.joint_in_image_px;
    const float centre_x_px = 0.5f * (t[body::kLeftShoulder].x + t[body::kRightShoulder].x) + cloth.box_offset_px;
    const float half_px = band_half_px(f);
    cv::rectangle(mask, cv::Point2f(centre_x_px - half_px, q[body::kLeftShoulder].y),
                  cv::Point2f(centre_x_px + half_px, q[body::kLeftHip].y), 255, -1);
    if (f == 0) first_image = image.clone();
    if (f >= 1 && cloth.cover_rects_px.empty()) {
      image(cv::Range(cover_top_y_px, cover_bottom_y_px), cv::Range::all()).setTo(128);
    }
    for (const cv::Rect& rect : cloth.cover_rects_px) {
      if (f >= 1) image((rect + cv::Point(cvRound(shift.x), cvRound(shift.y))) & cv::Rect(cv::Point(0, 0), image.size())).setTo(128);
    }
    if (f >= 1 && cloth.tracked_joint >= 0) {
      // Pixel u of the patch shows the start's texture at (start joint) + (u - true joint).
      const int j = cloth.tracked_joint, half = cloth.tracked_patch_half_px;
      const cv::Point at(cvRound(t[j].x), cvRound(t[j].y));
      const cv::Rect patch_rect(at.x - half, at.y - half, 2 * half + 1, 2 * half + 1);
      const bool inside = (patch_rect & cv::Rect(cv::Point(0, 0), image.size())) == patch_rect;
      EXPECT_TRUE(inside) << "the tracked joint's patch leaves the image in frame " << f;
      cv::Mat patch;
      cv::getRectSubPix(first_image, patch_rect.size(), start_truth[j] + (cv::Point2f(at) - t[j]), patch);
      if (inside) patch.copyTo(image(patch_rect));
    }
    if (f == 0) {
      start_truth = t;
      tracker.Start(image, truth, mask);
      run.tracked = truth;
    } else {
      run.tracked = tracker.Track(image, mask);
    }
    run.truth = truth;
    run.lost.push_back(tracker.lost());
    run.last_mask = mask;
  }
  return run;
}

constexpr int kTorsoJoints[] = {body::kNeck, body::kLeftShoulder, body::kRightShoulder, body::kLeftHip, body::kRightHip};

// The turn of walk-across: from facing the camera to side-on, the yaw growing 6 degrees a frame (84 at frame
// 14). The shoulders and hips close toward the centre line (x cos yaw), each arm and leg (the root's next
// two joints) moving with its shoulder or hip, and the torso's silhouette narrows to its side-on width,
// side_on_torso_ratio x its frontal (an elliptic cross-section).
double TurnYawRad(int f) { return f * 6.0 * M_PI / 180; }

void TurnShoulders(int f, Pose2D* pose, bool hips_too = true) {
  auto& p = pose->joint_in_image_px;
  const float centre_x_px = p[body::kNeck].x, c = static_cast<float>(std::cos(TurnYawRad(f)));
  for (int root : {body::kLeftShoulder, body::kRightShoulder, body::kLeftHip, body::kRightHip}) {
    if (!hips_too && (root == body::kLeftHip || root == body::kRightHip)) continue;
    const float dx_px = (p[root].x - centre_x_px) * (c - 1);
    for (int j = root; j < root + 3; ++j) p[j].x += dx_px;
  }
}

Pose2D TurnedRestPose(int f) {
  Pose2D pose = RestImagePose({0, 0});
  TurnShoulders(f, &pose);
  return pose;
}

// Half the torso box's width: 6 px beyond the shoulders when frontal.
float FrontalBandHalfPx() {
  const Pose2D rest = RestImagePose({0, 0});
  return rest.joint_in_image_px[body::kLeftShoulder].x - rest.joint_in_image_px[body::kNeck].x + 6;
}

float TurnedBandHalfPx(int f) {
  const double k = TrackerOptions{}.side_on_torso_ratio, c = std::cos(TurnYawRad(f)), s = std::sin(TurnYawRad(f));
  return static_cast<float>(FrontalBandHalfPx() * std::sqrt(c * c + k * k * s * s));
}

TEST(Tracker, LostTorsoJointsCloseUpAsTheTorsoTurnsSideOn) {
  // walk-across turns from facing the camera to walking across it (TurnedRestPose).
  constexpr int kFrames = 15;
  const auto pose_at = [](int f) { return TurnedRestPose(f); };
  const auto band_half_px = [](int f) { return TurnedBandHalfPx(f); };
  TrackerOptions with, without;
  with.thigh_max_width = without.thigh_max_width = 0;  // the thighs' rule would also move the lost hips
  without.turned_torso_ratio = 0;
  const TorsoRun turned = TrackTorsoUnderPlainCloth(with, kFrames, pose_at, band_half_px);
  const TorsoRun frontal = TrackTorsoUnderPlainCloth(without, kFrames, pose_at, band_half_px);
  for (int f = 2; f < kFrames; ++f) {  // the premise: all five lost
    for (int j : kTorsoJoints) EXPECT_TRUE(turned.lost[f][j]) << "frame " << f << " " << body::kFileNames[j];
  }
  // In x, which is all the rule moves (the figure does not move up or down here).
  for (int j : kTorsoJoints) {
    const float with_px = std::abs(turned.tracked.joint_in_image_px[j].x - turned.truth.joint_in_image_px[j].x);
    const float without_px = std::abs(frontal.tracked.joint_in_image_px[j].x - frontal.truth.joint_in_image_px[j].x);
    EXPECT_LT(with_px, 2.5f) << body::kFileNames[j];
    std::printf("%s: x %.1f px off with the turn rule, %.1f px without\n", std::string(body::kFileNames[j]).c_str(),
                with_px, without_px);
  }
  // Without the rule, the pairs stay far wider than the truth's (the shoulders keep their frontal width;
  // the silhouette pulls the trailing side's joints in as the figure moves on, which closes the hips by
  // half and brings some joints near the truth by chance).
  // Measured: shoulders 45.1 px apart against 4.7, hips 15.7 against 3.5.
  struct Pair { int left, right; float min_excess_without_px; };
  for (const Pair& pair : {Pair{body::kLeftShoulder, body::kRightShoulder, 30}, Pair{body::kLeftHip, body::kRightHip, 10}}) {
    const int left = pair.left, right = pair.right;
    const auto width = [&](const Pose2D& pose) { return pose.joint_in_image_px[left].x - pose.joint_in_image_px[right].x; };
    EXPECT_GT(width(frontal.tracked) - width(frontal.truth), pair.min_excess_without_px) << body::kFileNames[left];
    EXPECT_NEAR(width(turned.tracked), width(turned.truth), 2.0f) << body::kFileNames[left];
    std::printf("%s and its pair: %.1f px apart with the rule, %.1f without, %.1f in truth\n",
                std::string(body::kFileNames[left]).c_str(), width(turned.tracked), width(frontal.tracked), width(turned.truth));
  }
}

TEST(Tracker, ATurningTorsosLostJointsCloseOnWhatIsStillTracked) {
  // The turn again, with three things the test above does not have. One shoulder stays tracked (its texture
  // moves with it), so the lost one must close on it; the torso box sits 5 px off the shoulders' middle
  // (toward the lost shoulder; the side does not matter), so that closing about the band's middle instead
  // would be about 5 px off; and the neck (with the spine and head) sits 12 px from the shoulders' middle
  // toward the lost shoulder, so a lost neck must keep that offset x cos yaw. To frame 12 (72 degrees), the first side-on frame, where cos yaw is still 0.31 and
  // the neck's offset 3.7 px. Each side in turn.
  constexpr int kFrames = 13;
  struct Case {
    int tracked, lost;
    float neck_offset_px, box_offset_px;
  };
  for (const Case& c : {Case{body::kLeftShoulder, body::kRightShoulder, -12, -5},
                        Case{body::kRightShoulder, body::kLeftShoulder, 12, 5}}) {
    SCOPED_TRACE(body::kFileNames[c.tracked]);
    const auto pose_at = [&](int f) {
      Pose2D pose = RestImagePose({0, 0});
      // The spine too: left at the shoulders' middle, its 12 px-thick line would widen the band.
      for (int j : {body::kAbdomen, body::kChest, body::kNeck, body::kHead}) pose.joint_in_image_px[j].x += c.neck_offset_px;
      TurnShoulders(f, &pose);  // about the neck: the shoulders' middle closes on it too
      return pose;
    };
    const auto band_half_px = [](int f) { return TurnedBandHalfPx(f); };
    PlainCloth cloth;
    cloth.tracked_joint = c.tracked;
    cloth.box_offset_px = c.box_offset_px;
    TrackerOptions with, without;
    with.thigh_max_width = without.thigh_max_width = 0;
    with.window_px = without.window_px = 15;  // inside the patch, and clear of the neck until the last frames
    without.turned_torso_ratio = 0;
    const TorsoRun run = TrackTorsoUnderPlainCloth(with, kFrames, pose_at, band_half_px, cloth);
    const TorsoRun off = TrackTorsoUnderPlainCloth(without, kFrames, pose_at, band_half_px, cloth);
    // The premises: one shoulder tracked all along, the other and the neck lost; the neck's offset from the
    // shoulders' middle still over 3 px in the truth's last frame.
    for (int f = 2; f < kFrames; ++f) {
      EXPECT_FALSE(run.lost[f][c.tracked]) << "frame " << f;
      EXPECT_TRUE(run.lost[f][c.lost] && run.lost[f][body::kNeck]) << "frame " << f;
    }
    const auto& t = run.truth.joint_in_image_px;
    const float truth_neck_offset_px = t[body::kNeck].x - 0.5f * (t[body::kLeftShoulder].x + t[body::kRightShoulder].x);
    EXPECT_GT(std::abs(truth_neck_offset_px), 3.0f);
    // And the band's middle (the mask's run on the band's middle row) over 3 px from the shoulders'.
    const float shoulders_x_px = 0.5f * (t[body::kLeftShoulder].x + t[body::kRightShoulder].x);
    const int band_y = cvRound(t[body::kLeftShoulder].y + 0.35f * (t[body::kLeftHip].y - t[body::kLeftShoulder].y));
    const auto run_px = MaskRowRuns(run.last_mask, band_y);
    const auto band = std::find_if(run_px.begin(), run_px.end(), [&](const std::pair<int, int>& r) {
      return r.first <= cvRound(shoulders_x_px) && cvRound(shoulders_x_px) <= r.second;
    });
    ASSERT_NE(band, run_px.end());
    EXPECT_GT(std::abs(0.5f * static_cast<float>(band->first + band->second) - shoulders_x_px), 3.0f);
    for (int j : {c.tracked, c.lost, static_cast<int>(body::kNeck)}) {
      const float with_px = std::abs(run.tracked.joint_in_image_px[j].x - t[j].x);
      const float without_px = std::abs(off.tracked.joint_in_image_px[j].x - t[j].x);
      EXPECT_LT(with_px, 1.5f) << body::kFileNames[j];
      if (j != c.tracked) {
        EXPECT_GT(without_px, 5.0f) << body::kFileNames[j];
      }
      std::printf("%s tracked, %s: x %.1f px off with the turn rule, %.1f px without\n",
                  std::string(body::kFileNames[c.tracked]).c_str(), std::string(body::kFileNames[j]).c_str(), with_px,
                  without_px);
    }
    // Without the rule the lost shoulder keeps its frontal distance from the tracked one.
    const auto apart = [](const Pose2D& pose) {
      return pose.joint_in_image_px[body::kLeftShoulder].x - pose.joint_in_image_px[body::kRightShoulder].x;
    };
    EXPECT_GT(apart(off.tracked) - apart(off.truth), 20.0f);
  }
}

// `rest` with each ankle at its hip + ankle_from_hip_px[leg] (left, right), and each knee where the rest's
// thigh and shank lengths meet, on the side of the hip -> ankle line whose x has the sign of knee_side_x
// (+1: in front for a walker facing right).
// Where a thigh from `hip` and a shank from `ankle` meet, on the side of the hip -> ankle line whose x has
// the sign of side_x (on the line when the leg is at least thigh + shank long).
cv::Point2f TwoCirclePoint(cv::Point2f hip, cv::Point2f ankle, float thigh_px, float shank_px, float side_x) {
  const cv::Point2f hip_to_ankle = ankle - hip;
  const float leg_px = std::hypot(hip_to_ankle.x, hip_to_ankle.y);
  const cv::Point2f along = hip_to_ankle * (1 / leg_px), normal(-along.y, along.x);
  const float along_px = (leg_px * leg_px + thigh_px * thigh_px - shank_px * shank_px) / (2 * leg_px);
  return hip + along * along_px +
         (normal.x * side_x > 0 ? normal : -normal) * std::sqrt(std::max(0.0f, thigh_px * thigh_px - along_px * along_px));
}

Pose2D WithLegs(const Pose2D& rest, const std::array<cv::Point2f, 2>& ankle_from_hip_px, float knee_side_x = 1) {
  Pose2D pose = rest;
  const auto& r = rest.joint_in_image_px;
  auto& p = pose.joint_in_image_px;
  for (int leg : {0, 1}) {
    const int ankle = leg == 0 ? body::kLeftAnkle : body::kRightAnkle;
    const int knee = body::kParents[ankle], hip = body::kParents[knee];
    p[ankle] = r[hip] + ankle_from_hip_px[leg];
    p[knee] = TwoCirclePoint(p[hip], p[ankle], Distance(r[hip], r[knee]), Distance(r[knee], r[ankle]), knee_side_x);
  }
  return pose;
}

TEST(Tracker, LostKneesOfASideOnWalkerGoInFrontOfTheirLegs) {
  // A walker mid-stride, moving right at 3 px a frame (0.017 of the figure's height): each ankle 30 px
  // behind its hip's x and 20 px above its rest height, so that the leg is shorter than thigh + shank and
  // the knee bends forward, where the thigh and shank lengths meet in front of the hip -> ankle line (23.5
  // px off it). The figure moves with the texture, so the hips and ankles are tracked; plain cloth over the
  // knees' rows (over each knee for the split below) loses the knees. The torso band narrows as in the turn (TurnedBandHalfPx): side-on from
  // frame 12. And straight legs (the rest's, as long as thigh + shank): the knee stays on the line at the
  // thigh's share. The rule off leaves it there too (it follows its hip), and with thigh and shank alike the
  // two-circle point is that point as well, so this case pins where the rule puts a straight leg's knee,
  // not which of its branches does it. And legs across the image (a split, each knee bent behind its
  // line): the rule must leave them, as a leg that does not hang has no front side to tell by x.
  constexpr int kFrames = 15;
  const Pose2D rest = RestImagePose({0, 0});
  const auto& r = rest.joint_in_image_px;
  const cv::Point2f rest_ankle_from_hip = r[body::kLeftAnkle] - r[body::kLeftHip];
  const float rest_leg_px = std::hypot(rest_ankle_from_hip.x, rest_ankle_from_hip.y);
  const cv::Point2f stride_ankle = rest_ankle_from_hip + cv::Point2f(-30, -20);
  const Pose2D stride = WithLegs(rest, {stride_ankle, stride_ankle});
  const Pose2D straight = WithLegs(rest, {rest_ankle_from_hip, rest_ankle_from_hip});
  // Each ankle out to its own side, 21 degrees below level; the knees behind (-x) of their lines. (The
  // left knee, behind its line, is below its ankle: the knee-above-ankle rule raises it, rule on or off.)
  const Pose2D split =
      WithLegs(rest, {cv::Point2f(0.8f, 0.3f) * rest_leg_px, cv::Point2f(-0.8f, 0.3f) * rest_leg_px}, -1);
  // The premises of the legs: each knee a thigh from its hip and a shank from its ankle; the stride's leg
  // more than 10 px shorter than thigh + shank, the straight one not shorter; the split's not hanging (its
  // hip -> ankle over 60 degrees from straight down, kMinHangCos) and bent.
  for (int knee : {body::kLeftKnee, body::kRightKnee}) {
    const int hip = body::kParents[knee], ankle = knee + 1;
    for (const Pose2D* legs : {&stride, &straight, &split}) {
      const auto& p = legs->joint_in_image_px;
      EXPECT_NEAR(Distance(p[hip], p[knee]), Distance(r[hip], r[knee]), 0.01f) << body::kFileNames[knee];
      EXPECT_NEAR(Distance(p[knee], p[ankle]), Distance(r[knee], r[ankle]), 0.01f) << body::kFileNames[knee];
    }
    const auto leg_px = [&](const Pose2D& legs) {
      return Distance(legs.joint_in_image_px[hip], legs.joint_in_image_px[ankle]);
    };
    EXPECT_LT(leg_px(stride), rest_leg_px - 10) << body::kFileNames[knee];
    EXPECT_GE(leg_px(straight), rest_leg_px - 0.01f) << body::kFileNames[knee];
    EXPECT_LT(split.joint_in_image_px[ankle].y - split.joint_in_image_px[hip].y, 0.5f * leg_px(split))
        << body::kFileNames[knee];
    EXPECT_LT(leg_px(split), rest_leg_px - 10) << body::kFileNames[knee];
  }
  TrackerOptions with;
  with.min_travel_per_frame = 0.01;
  with.travel_window_frames = 10;  // full from frame 11; the band is side-on from frame 12
  TrackerOptions without = with;
  without.side_on_knees_forward = false;
  enum class Expect { kInFront, kOnTheLine, kLeftAlone };
  struct Case {
    const char* name;
    const Pose2D* legs;
    float step_px;
    bool side_on;
    bool backward_in_time;  // the tracker told so: the walker faces right but moves left in the image
    Expect expect;
  };
  // Slow: 1 px a frame is 10 px over the window, under its 17.5.
  for (const Case& c : {Case{"walking side-on", &stride, 3, true, false, Expect::kInFront},
                        Case{"standing side-on", &stride, 0, true, false, Expect::kLeftAlone},
                        Case{"slow side-on", &stride, 1, true, false, Expect::kLeftAlone},
                        Case{"walking frontal", &stride, 3, false, false, Expect::kLeftAlone},
                        Case{"side-on, tracked backward in time", &stride, -3, true, true, Expect::kInFront},
                        Case{"walking side-on, legs straight", &straight, 3, true, false, Expect::kOnTheLine},
                        Case{"walking side-on, legs across the image", &split, 3, true, false, Expect::kLeftAlone}}) {
    SCOPED_TRACE(c.name);
    const auto& legs = c.legs->joint_in_image_px;
    // The shoulders and arms turn as well (the silhouette's torso would not narrow otherwise), the legs keep
    // their pose under their hips.
    const auto pose_at = [&](int f) {
      Pose2D pose = *c.legs;
      TurnShoulders(f, &pose, /*hips_too=*/false);
      return pose;
    };
    // Over the knees' rows; over each knee in a square for the split, whose right knee shares rows with the
    // hips and left knee with the ankles.
    PlainCloth cloth;
    cloth.step_px = c.step_px;
    if (c.legs == &split) {
      for (int knee : {body::kLeftKnee, body::kRightKnee}) {
        cloth.cover_rects_px.emplace_back(cvRound(legs[knee].x) - 14, cvRound(legs[knee].y) - 14, 30, 30);
      }
    } else {
      cloth.cover_top_y_px = legs[body::kLeftKnee].y - 14;
      cloth.cover_bottom_y_px = legs[body::kLeftKnee].y + 15;
    }
    const auto band = [&](int f) { return c.side_on ? TurnedBandHalfPx(f) : FrontalBandHalfPx(); };
    TrackerOptions this_with = with, this_without = without;
    this_with.backward_in_time = this_without.backward_in_time = c.backward_in_time;
    const TorsoRun run = TrackTorsoUnderPlainCloth(this_with, kFrames, pose_at, band, cloth);
    const TorsoRun off = TrackTorsoUnderPlainCloth(this_without, kFrames, pose_at, band, cloth);
    for (int knee : {body::kLeftKnee, body::kRightKnee}) {
      const int ankle = knee + 1, hip = body::kParents[knee];
      EXPECT_TRUE(run.lost.back()[knee]) << body::kFileNames[knee];  // the premises: the rule looks at it
      EXPECT_FALSE(run.lost.back()[ankle] || run.lost.back()[hip]) << body::kFileNames[knee];
      const auto& q = run.tracked.joint_in_image_px;
      const float with_px = Distance(q[knee], run.truth.joint_in_image_px[knee]);
      const float without_px = Distance(off.tracked.joint_in_image_px[knee], off.truth.joint_in_image_px[knee]);
      switch (c.expect) {
        case Expect::kInFront:
          EXPECT_LT(with_px, 3.0f) << body::kFileNames[knee];
          EXPECT_GT(without_px, 10.0f) << body::kFileNames[knee];
          break;
        case Expect::kOnTheLine: {  // at the thigh's share of the tracked hip -> ankle
          const cv::Point2f on_line = q[hip] + (q[ankle] - q[hip]) * (Distance(r[hip], r[knee]) / rest_leg_px);
          EXPECT_LT(Distance(q[knee], on_line), 0.5f) << body::kFileNames[knee];
          EXPECT_LT(with_px, 1.5f) << body::kFileNames[knee];
          break;
        }
        case Expect::kLeftAlone: {
          EXPECT_EQ(q[knee], off.tracked.joint_in_image_px[knee]) << body::kFileNames[knee];
          // The premise that leaving it is a choice: the rule's point in front is elsewhere.
          const cv::Point2f in_front =
              TwoCirclePoint(q[hip], q[ankle], Distance(r[hip], r[knee]), Distance(r[knee], r[ankle]), 1);
          EXPECT_GT(Distance(q[knee], in_front), 5.0f) << body::kFileNames[knee];
          break;
        }
      }
      std::printf("%s, %s: %.1f px off with the rule, %.1f px without\n", c.name,
                  std::string(body::kFileNames[knee]).c_str(), with_px, without_px);
    }
  }
}

TEST(Tracker, ArmsLeavingTheTorsosSidesAreNotATurn) {
  // Frontal all along, but the arms hang against the torso's sides in the first frames (the band 10 px
  // wider each side) and leave them from frame 2: the band narrows to 0.74 of its start with no turn at all
  // (byebye and dribble's chest rows do this as an arm moves). The lost shoulders and hips must keep their
  // width: the rule waits for a band under turned_torso_ratio (0.55) of its start. (The rest pose is a
  // T-pose: the torso box 10 px wider each side in frames 0-1 stands in for the arms.)
  constexpr int kFrames = 8;
  const auto pose_at = [](int) { return RestImagePose({0, 0}); };
  const auto band_half_px = [](int f) { return FrontalBandHalfPx() + (f < 2 ? 10.0f : 0.0f); };
  TrackerOptions with, without, looser;
  with.thigh_max_width = without.thigh_max_width = looser.thigh_max_width = 0;
  without.turned_torso_ratio = 0;
  looser.turned_torso_ratio = 0.8;
  const TorsoRun kept = TrackTorsoUnderPlainCloth(with, kFrames, pose_at, band_half_px);
  const TorsoRun off = TrackTorsoUnderPlainCloth(without, kFrames, pose_at, band_half_px);
  const TorsoRun fired = TrackTorsoUnderPlainCloth(looser, kFrames, pose_at, band_half_px);
  for (int j : kTorsoJoints) {
    EXPECT_TRUE(kept.lost.back()[j]) << body::kFileNames[j];  // the premise: the rule would look at them
    EXPECT_EQ(kept.tracked.joint_in_image_px[j], off.tracked.joint_in_image_px[j]) << body::kFileNames[j];
  }
  // The premise that the threshold is what holds it: at 0.8 the same frames close the shoulders up.
  const auto shoulders_apart = [](const Pose2D& pose) {
    return pose.joint_in_image_px[body::kLeftShoulder].x - pose.joint_in_image_px[body::kRightShoulder].x;
  };
  EXPECT_LT(shoulders_apart(fired.tracked), shoulders_apart(kept.tracked) - 8);
  std::printf("shoulders %.1f px apart, %.1f with the threshold at 0.8\n", shoulders_apart(kept.tracked),
              shoulders_apart(fired.tracked));
}

TEST(Tracker, DeriveTorsoJointsUsesTheAnthropometricProportions) {
  Pose2D pose = RestImagePose({0, 0});
  const Pose2D truth = pose;
  pose.joint_in_image_px[body::kChest] = pose.joint_in_image_px[body::kAbdomen] = cv::Point2f(0, 0);
  DeriveTorsoJoints(&pose);
  EXPECT_LT(Distance(pose.joint_in_image_px[body::kChest], truth.joint_in_image_px[body::kChest]), 1e-3f);
  EXPECT_LT(Distance(pose.joint_in_image_px[body::kAbdomen], truth.joint_in_image_px[body::kAbdomen]), 1e-3f);
}

TEST(Tracker, RayExitIsWhereTheRayLeavesTheMask) {
  cv::Mat mask = cv::Mat::zeros(100, 100, CV_8U);
  cv::rectangle(mask, cv::Rect(10, 45, 61, 11), 255, -1);  // x 10..70
  cv::rectangle(mask, cv::Rect(72, 45, 1, 11), 255, -1);   // a one-pixel gap is not an exit
  EXPECT_NEAR(RayExit(mask, {20, 50}, {1, 0}, 100), 52, 0.5);
  EXPECT_EQ(RayExit(mask, {20, 50}, {1, 0}, 40), -1);       // still inside at the search limit
  EXPECT_EQ(RayExit(mask, {5, 50}, {1, 0}, 100), -1);       // starts outside
  EXPECT_NEAR(RayExit(mask, {20, 50}, {0, 1}, 100), 5, 0.5);  // across the bar
}

// ---- Real clip: track dribble.mp4 from the truth's first frame (skips without ../shared). ----

TEST(Tracker, SharedSyntheticClip) {
  const std::filesystem::path dir = std::filesystem::path(VID2RIG_SHARED_DIR) / "data" / "synthetic";
  if (!std::filesystem::exists(dir / "dribble.mp4")) GTEST_SKIP() << "../shared absent: no synthetic clips";
  for (const char* name : {"dribble"}) {  // byebye and jump also work here; left out to keep the unit run short
    std::ifstream in(dir / (std::string(name) + ".truth.json"));
    const cv::Mat background = cv::imread((dir / (std::string(name) + ".background.png")).string());
    cv::VideoCapture video((dir / (std::string(name) + ".mp4")).string());
    if (!in || background.empty() || !video.isOpened()) continue;
    const nlohmann::json truth = nlohmann::json::parse(in);
    const double s = truth["pixels_per_metre"].get<double>();
    const auto truth_pose = [&](int f) {
      Pose2D p;
      const auto& frame = truth["frames"][f];
      for (int j = 0; j < body::kJointCount; ++j) {
        p.joint_in_image_px[j] = cv::Point2f(frame["2d"][j][0].get<float>(), frame["2d"][j][1].get<float>());
        p.confidence[j] = 1;
      }
      return p;
    };
    // Image bone bounds from the truth's 3D bones (the pipeline gets them from the lift's body scale).
    std::array<float, body::kJointCount> bone_px{};
    for (const auto& frame : truth["frames"]) {
      for (int j = 1; j < body::kJointCount; ++j) {
        const auto& a = frame["3d"][j];
        const auto& b = frame["3d"][body::kParents[j]];
        const double l = std::hypot(a[0].get<double>() - b[0].get<double>(), a[1].get<double>() - b[1].get<double>(),
                                    a[2].get<double>() - b[2].get<double>());
        bone_px[j] = std::max(bone_px[j], static_cast<float>(1.02 * s * l));
      }
    }
    JointTracker tracker(TrackerOptions{}, bone_px);
    const double size = std::max(truth["width"].get<int>(), truth["height"].get<int>());
    std::vector<double> errors;
    cv::Mat frame, gray, difference, mask;
    const int frames = static_cast<int>(truth["frames"].size());
    for (int f = 0; f < frames && video.read(frame); ++f) {
      cv::absdiff(frame, background, difference);
      cv::cvtColor(difference, difference, cv::COLOR_BGR2GRAY);
      cv::threshold(difference, mask, 25, 255, cv::THRESH_BINARY);
      cv::morphologyEx(mask, mask, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, {3, 3}));
      cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, {7, 7}));
      cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
      const Pose2D expected = truth_pose(f);
      if (f == 0) {
        tracker.Start(gray, expected, mask);
        continue;
      }
      const Pose2D tracked = tracker.Track(gray, mask);
      for (int j = 0; j < body::kJointCount; ++j) {
        errors.push_back(100 * Distance(tracked.joint_in_image_px[j], expected.joint_in_image_px[j]) / size);
      }
    }
    ASSERT_FALSE(errors.empty());
    double mean = 0;
    for (double e : errors) mean += e / errors.size();
    std::sort(errors.begin(), errors.end());
    const double p95 = errors[errors.size() * 95 / 100];
    int within2 = 0;
    for (double e : errors) within2 += e <= 2;
    std::printf("[ track %-8s ] frames %d  2D error mean %.2f %%  p95 %.2f %%  max %.2f %%  PCK@2%% %.1f %%\n", name,
                frames, mean, p95, errors.back(), 100.0 * within2 / errors.size());
    // Measured (fifteenth session): mean 1.76 %, p95 5.17 %. A tracker that returns its start pose scores
    // 3.44 % and 8.71 %. Bounds: measured + 20 %.
    EXPECT_LT(mean, 2.1) << name;
    EXPECT_LT(p95, 6.2) << name;
  }
}

}  // namespace
}  // namespace vid2rig
