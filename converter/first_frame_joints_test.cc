#include "converter/first_frame_joints.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fmt/core.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "converter/segmentation.h"
#include "converter/video_source.h"
#include "skeleton/anthropometry.h"

namespace vid2rig {
namespace {
namespace a = anthropometry;

// A standing figure built from body::StandardRestPositions, drawn as thick lines and ellipses, with its
// true image joints.
struct Figure {
  double height_px = 300;
  cv::Point2d floor_centre{320, 440};  // image point under the body centre line, on the floor
  double arm_deg = 30;                 // each arm's angle from hanging straight down (90 = T-pose)
  double leg_deg = 0;                  // each leg's angle out from vertical
  Facing facing = Facing::kFront;
};

struct DrawnFigure {
  cv::Mat mask;
  Pose2D truth;
};

DrawnFigure Draw(const Figure& fig, cv::Size size = {640, 480}) {
  const auto rest = body::StandardRestPositions(1.0);  // fractions of H
  const double H = fig.height_px;
  // Subject's +X is image right when facing the camera, image left from behind.
  const double x_sign = fig.facing == Facing::kFront ? 1 : -1;
  const auto image = [&](const glm::vec3& p) {
    return cv::Point2d(fig.floor_centre.x + x_sign * p.x * H, fig.floor_centre.y - p.y * H);
  };
  std::array<cv::Point2d, body::kJointCount> joint;
  for (int j = 0; j < body::kJointCount; ++j) joint[j] = image(rest[j]);
  // Limbs turn about their root joint.
  const auto limb = [&](int root, int mid, int end, double degrees, double outward_sign, double length_mid,
                        double length_end) {
    const double t = degrees * M_PI / 180;
    const cv::Point2d dir(outward_sign * std::sin(t), std::cos(t));
    joint[mid] = joint[root] + length_mid * H * dir;
    joint[end] = joint[root] + (length_mid + length_end) * H * dir;
    return dir;
  };
  const double left_out = x_sign;  // image direction of the subject's left
  const cv::Point2d left_arm = limb(body::kLeftShoulder, body::kLeftElbow, body::kLeftWrist, fig.arm_deg, left_out, a::kUpperArm, a::kForearm);
  const cv::Point2d right_arm = limb(body::kRightShoulder, body::kRightElbow, body::kRightWrist, fig.arm_deg, -left_out, a::kUpperArm, a::kForearm);
  limb(body::kLeftHip, body::kLeftKnee, body::kLeftAnkle, fig.leg_deg, left_out, a::kThigh, a::kShank);
  limb(body::kRightHip, body::kRightKnee, body::kRightAnkle, fig.leg_deg, -left_out, a::kThigh, a::kShank);
  // The figure stands on the floor: lift it by what spread legs lose in height.
  const double lift = (a::kThigh + a::kShank) * H * (1 - std::cos(fig.leg_deg * M_PI / 180));
  for (auto& p : joint) p.y += lift;

  cv::Mat mask = cv::Mat::zeros(size, CV_8U);
  const auto line = [&mask](cv::Point2d p, cv::Point2d q, double thickness) {
    cv::line(mask, p, q, 255, std::max(1, static_cast<int>(std::lround(thickness))), cv::LINE_8);
  };
  const double r = 0.035 * H;
  // Head: a disc from chin to top.
  cv::circle(mask, joint[body::kHead], static_cast<int>(std::lround(a::kHeadHeight / 2 * H)), 255, cv::FILLED);
  line(joint[body::kHead], joint[body::kChest], 0.06 * H);
  // Torso from the shoulders to the hips, and the pelvis down to the crotch (0.47 H).
  const cv::Point2d ls = joint[body::kLeftShoulder], rs = joint[body::kRightShoulder];
  const cv::Point2d lh = joint[body::kLeftHip], rh = joint[body::kRightHip];
  std::vector<cv::Point> torso = {ls + cv::Point2d(0, -r), rs + cv::Point2d(0, -r), rs + cv::Point2d(x_sign * 0.03 * H, 0.1 * H),
                                  rh + cv::Point2d(0, -0.02 * H), lh + cv::Point2d(0, -0.02 * H), ls + cv::Point2d(-x_sign * 0.03 * H, 0.1 * H)};
  cv::fillConvexPoly(mask, torso, 255);
  const cv::Point2d hip_centre = 0.5 * (lh + rh);
  cv::ellipse(mask, hip_centre, cv::Size(static_cast<int>(0.5 * cv::norm(lh - rh) + r), static_cast<int>(0.06 * H)), 0, 0, 360, 255, cv::FILLED);
  // Arms with hands, legs with feet.
  for (const auto& [s, e, w, dir] : {std::tuple{body::kLeftShoulder, body::kLeftElbow, body::kLeftWrist, left_arm},
                                     std::tuple{body::kRightShoulder, body::kRightElbow, body::kRightWrist, right_arm}}) {
    line(joint[s], joint[e], 2 * r);
    line(joint[e], joint[w], 1.8 * r);
    line(joint[w], joint[w] + 0.8 * a::kHand * H * dir, 1.6 * r);
  }
  for (const auto& [h, k, an] : {std::tuple{body::kLeftHip, body::kLeftKnee, body::kLeftAnkle},
                                 std::tuple{body::kRightHip, body::kRightKnee, body::kRightAnkle}}) {
    line(joint[h], joint[k], 2.2 * r);
    line(joint[k], joint[an], 2 * r);
    const cv::Point2d foot_top = joint[an];
    cv::rectangle(mask, cv::Point2d(foot_top.x - r, foot_top.y), cv::Point2d(foot_top.x + r, fig.floor_centre.y), 255, cv::FILLED);
  }
  DrawnFigure drawn{mask, {}};
  for (int j = 0; j < body::kJointCount; ++j) {
    drawn.truth.joint_in_image_px[j] = cv::Point2f(static_cast<float>(joint[j].x), static_cast<float>(joint[j].y));
    drawn.truth.confidence[j] = 1;
  }
  return drawn;
}

double WorstError(const Pose2D& found, const Pose2D& truth, std::string* worst_joint) {
  double worst = 0;
  for (int j = 0; j < body::kJointCount; ++j) {
    const double e = cv::norm(found.joint_in_image_px[j] - truth.joint_in_image_px[j]);
    if (e > worst) {
      worst = e;
      *worst_joint = std::string(body::kFileNames[j]);
    }
  }
  return worst;
}

struct Case {
  double arm_deg, leg_deg, height_px;
  cv::Point2d floor_centre;
};

class FirstFrameJointsOnDrawnFigures : public ::testing::TestWithParam<Case> {};

// Every one of the 16 joints within 1 % of the figure's height plus a pixel, for arms from hanging to a
// T-pose, legs together or apart, anywhere in the frame and at any scale. Measured (fifteenth session):
// 0.50-0.82 % of the height, 1.0-2.9 px.
TEST_P(FirstFrameJointsOnDrawnFigures, AllJointsWithinOnePercentOfHeight) {
  const Case c = GetParam();
  Figure fig;
  fig.arm_deg = c.arm_deg;
  fig.leg_deg = c.leg_deg;
  fig.height_px = c.height_px;
  fig.floor_centre = c.floor_centre;
  const DrawnFigure drawn = Draw(fig, {800, 600});
  const auto pose = LocateFirstFrameJoints(drawn.mask, Facing::kFront, {});
  ASSERT_TRUE(pose.has_value()) << pose.error().message;
  std::string worst_joint;
  const double worst = WorstError(*pose, drawn.truth, &worst_joint);
  std::printf("arms %.0f, legs %.0f, %.0f px tall: worst joint %s %.1f px off (%.2f %% of height)\n", c.arm_deg,
              c.leg_deg, c.height_px, worst_joint.c_str(), worst, 100 * worst / c.height_px);
  EXPECT_LT(worst, 0.01 * c.height_px + 1) << "worst joint " << worst_joint << " off by " << worst << " px";
  for (int j = 0; j < body::kJointCount; ++j) EXPECT_GT(pose->confidence[j], 0.f) << body::kFileNames[j];
}

INSTANTIATE_TEST_SUITE_P(
    ArmsLegsPlacesScales, FirstFrameJointsOnDrawnFigures,
    ::testing::Values(Case{10, 0, 300, {400, 500}}, Case{20, 0, 300, {400, 500}}, Case{30, 0, 300, {400, 500}},
                      Case{45, 0, 300, {400, 500}}, Case{60, 0, 300, {400, 500}}, Case{75, 0, 300, {400, 500}},
                      Case{90, 0, 300, {400, 500}}, Case{30, 8, 300, {400, 500}}, Case{60, 12, 300, {400, 500}},
                      Case{25, 0, 150, {150, 300}}, Case{45, 6, 520, {420, 580}}, Case{90, 10, 400, {300, 480}}));

TEST(FirstFrameJoints, BackFacingPutsTheSubjectsLeftOnTheImageLeft) {
  Figure fig;
  fig.arm_deg = 40;
  fig.facing = Facing::kBack;
  const DrawnFigure drawn = Draw(fig);
  const auto pose = LocateFirstFrameJoints(drawn.mask, Facing::kBack, {});
  ASSERT_TRUE(pose.has_value());
  std::string worst_joint;
  EXPECT_LT(WorstError(*pose, drawn.truth, &worst_joint), 0.02 * fig.height_px) << worst_joint;
  EXPECT_LT(pose->joint_in_image_px[body::kLeftWrist].x, pose->joint_in_image_px[body::kRightWrist].x);
  // The same silhouette read as facing the camera swaps the sides.
  const auto front = LocateFirstFrameJoints(drawn.mask, Facing::kFront, {});
  ASSERT_TRUE(front.has_value());
  EXPECT_GT(front->joint_in_image_px[body::kLeftWrist].x, front->joint_in_image_px[body::kRightWrist].x);
}

// A CMU rig's shoulders (0.78 H high, narrower when turned 30 degrees from the camera) put the table's
// shoulder point outside the silhouette, where no direction from it stays inside: the arms were guessed
// hanging, the raised wrists 50 px off. They are followed from the nearest pixel inside. The mask is frame 0
// of the sweep clip sweep-cmu05_02-persp-yaw30-arm45 (tests/data/README.md), 385 px tall.
TEST(FirstFrameJoints, ArmsAreFollowedWhenTheTableShoulderMissesTheSilhouette) {
  const cv::Mat mask = cv::imread(std::string(VID2RIG_SOURCE_DIR) + "/tests/data/first_frame/cmu05_02_yaw30_arm45.mask.png",
                                  cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(mask.empty());
  const auto pose = LocateFirstFrameJoints(mask > 0, Facing::kFront, {});
  ASSERT_TRUE(pose.has_value()) << pose.error().message;
  const double height_px = 385;
  const struct { int joint; cv::Point2f truth; double within; } kExpected[] = {
      {body::kLeftWrist, {420.6f, 200.6f}, 0.02}, {body::kRightWrist, {231.4f, 205.3f}, 0.02},
      {body::kLeftElbow, {400.5f, 179.3f}, 0.05}, {body::kRightElbow, {247.4f, 185.3f}, 0.05}};
  for (const auto& e : kExpected) {
    EXPECT_EQ(pose->confidence[e.joint], 1.f) << body::kFileNames[e.joint] << " not placed from the silhouette";
    EXPECT_LT(cv::norm(pose->joint_in_image_px[e.joint] - e.truth), e.within * height_px) << body::kFileNames[e.joint];
  }
}

TEST(FirstFrameJoints, DerivedJointsFollowTheTable) {
  const DrawnFigure drawn = Draw(Figure{});
  const Pose2D pose = LocateFirstFrameJoints(drawn.mask, Facing::kFront, {}).value();
  const auto& p = pose.joint_in_image_px;
  // Chest on the centre line at chest height; abdomen between hip centre and chest; head above neck.
  EXPECT_NEAR(p[body::kChest].x, p[body::kNeck].x, 1e-3);
  const cv::Point2f hip_centre = 0.5f * (p[body::kLeftHip] + p[body::kRightHip]);
  const double navel = (a::kAbdomen - a::kHip) / (a::kChest - a::kHip);
  EXPECT_NEAR(p[body::kAbdomen].y, hip_centre.y + navel * (p[body::kChest].y - hip_centre.y), 1e-3);
  EXPECT_LT(p[body::kHead].y, p[body::kNeck].y);
  EXPECT_LT(p[body::kNeck].y, p[body::kChest].y);
  EXPECT_LT(p[body::kChest].y, p[body::kAbdomen].y);
}

TEST(FirstFrameJoints, RejectsEmptyAndTinySilhouettes) {
  EXPECT_EQ(LocateFirstFrameJoints(cv::Mat::zeros(100, 100, CV_8U), Facing::kFront, {}).error().kind, ErrorKind::kNoPerson);
  cv::Mat tiny = cv::Mat::zeros(100, 100, CV_8U);
  cv::rectangle(tiny, cv::Rect(40, 40, 5, 20), 255, cv::FILLED);
  EXPECT_EQ(LocateFirstFrameJoints(tiny, Facing::kFront, {}).error().kind, ErrorKind::kNoPerson);
}

TEST(AssessFirstFrame, AcceptsAnUprightSymmetricWholeBody) {
  for (double arm : {10.0, 45.0, 90.0}) {
    Figure fig;
    fig.arm_deg = arm;
    const FrameUsability u = AssessFirstFrame(Draw(fig).mask, {});
    EXPECT_TRUE(u.usable) << arm << " deg: " << u.reason;
    EXPECT_GT(u.score, 0.6);
  }
}

TEST(AssessFirstFrame, RejectsCutOffLeaningAndShapelessSilhouettes) {
  Figure fig;
  fig.floor_centre = {320, 520};  // feet below the frame
  FrameUsability u = AssessFirstFrame(Draw(fig).mask, {});
  EXPECT_FALSE(u.usable);
  EXPECT_NE(u.reason.find("border"), std::string::npos) << u.reason;

  cv::Mat leaning;
  const cv::Mat shear = (cv::Mat_<double>(2, 3) << 1, 0.35, -120, 0, 1, 0);
  cv::warpAffine(Draw(Figure{}).mask, leaning, shear, {640, 480}, cv::INTER_NEAREST);
  u = AssessFirstFrame(leaning, {});
  EXPECT_FALSE(u.usable);
  EXPECT_NE(u.reason.find("lean"), std::string::npos) << u.reason;

  cv::Mat blob = cv::Mat::zeros(480, 640, CV_8U);
  cv::ellipse(blob, cv::Point(320, 240), cv::Size(250, 60), 0, 0, 360, 255, cv::FILLED);
  EXPECT_FALSE(AssessFirstFrame(blob, {}).usable);
  EXPECT_FALSE(AssessFirstFrame(cv::Mat::zeros(480, 640, CV_8U), {}).usable);
}

// The target on the shared synthetic clips: frame 0, segmented with the clip's plate (walk-across:
// the temporal median), every one of the 14 tracked joints within 3 % of max(width, height) of the truth.
// Each clip is also held to its own measure (fifteenth session) + 20 %, so that one clip getting twice as
// bad under the target still fails.
TEST(FirstFrameJointsOnSharedClips, WorstTrackedJointWithinThreePercent) {
  const std::filesystem::path dir = std::filesystem::path(VID2RIG_SHARED_DIR) / "data" / "synthetic";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "../shared absent: " << dir;
  struct Clip { const char* name; double measured_pct; };
  for (const auto& [clip, measured_pct] : {Clip{"dribble", 1.60}, Clip{"byebye", 0.99}, Clip{"jump", 2.45},
                                           Clip{"walk-perspective", 1.94}, Clip{"walk-across", 1.71}}) {
    SCOPED_TRACE(clip);
    auto video = VideoSource::Open((dir / (std::string(clip) + ".mp4")).string(), {});
    ASSERT_TRUE(video.has_value()) << video.error().message;
    cv::Mat frame;
    ASSERT_TRUE(video->Read(&frame));
    const SegmentationOptions options;
    const auto samples = video->Sample(options.max_background_samples);
    ASSERT_TRUE(samples.has_value());
    const std::filesystem::path plate_path = dir / (std::string(clip) + ".background.png");
    const auto model = std::filesystem::exists(plate_path)
                           ? BackgroundFromPlate(cv::imread(plate_path.string()), *samples, options)
                           : BackgroundFromSamples(*samples, options);
    ASSERT_TRUE(model.has_value()) << model.error().message;
    Segmenter segmenter(*model, options);
    const Silhouette silhouette = segmenter.Segment(frame);
    ASSERT_TRUE(silhouette.found);
    EXPECT_TRUE(AssessFirstFrame(silhouette.mask, {}).usable);
    const auto pose = LocateFirstFrameJoints(silhouette.mask, Facing::kFront, {});
    ASSERT_TRUE(pose.has_value()) << pose.error().message;

    const nlohmann::json truth = nlohmann::json::parse(std::ifstream(dir / (std::string(clip) + ".truth.json")));
    const double scale = std::max(truth["width"].get<double>(), truth["height"].get<double>());
    double worst = 0;
    std::string worst_joint;
    for (const body::Joint j : body::kTrackedJoints) {
      const auto& t = truth["frames"][0]["2d"][static_cast<int>(j)];
      const cv::Point2d truth_px(t[0].get<double>(), t[1].get<double>());
      const double e = cv::norm(cv::Point2d(pose->joint_in_image_px[j]) - truth_px) / scale;
      if (e > worst) {
        worst = e;
        worst_joint = std::string(body::kFileNames[j]);
      }
    }
    std::printf("[ first frame ] %-17s background %-16s worst joint %-15s %.2f %% of max(w, h)\n", clip,
                model->method.c_str(), worst_joint.c_str(), 100 * worst);
    EXPECT_LT(worst, 0.03) << worst_joint;
    EXPECT_LT(100 * worst, 1.2 * measured_pct) << worst_joint;
  }
}


// The real Pose2Sim balancing clips against the projected .trc markers (tests/bench/pose2sim_truth.py
// writes the truth; the test makes it when /usr/bin/python3 is there). Reports the first frame's worst
// joint, and bounds it: neither clip has an upright, symmetric frame 0 (cam03 stands on one leg, cam01
// leans), so the bound is loose, but a segmentation that loses the person fails it (cam01's ghost once
// gave the wardrobe door: 22.6 %; measured 7.6 % on cam03 and 6.4 % on cam01).
TEST(FirstFrameJointsOnPose2Sim, WorstJointWithinTenPercent) {
  const std::filesystem::path dir = std::filesystem::path(VID2RIG_SHARED_DIR) / "data" / "video" / "pose2sim-balancing";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << "../shared absent: " << dir;
  struct Clip { const char* name; const char* calibration_name; Facing facing; bool plate; };
  for (const Clip& clip : {Clip{"cam03", "cam_03", Facing::kBack, true}, Clip{"cam01", "cam_01", Facing::kFront, false}}) {
    SCOPED_TRACE(clip.name);
    auto video = VideoSource::Open((dir / (std::string(clip.name) + ".mp4")).string(), {});
    ASSERT_TRUE(video.has_value()) << video.error().message;
    const std::filesystem::path truth_path = std::filesystem::temp_directory_path() / (std::string("vid2rig-") + clip.name + ".truth.json");
    const std::string command = fmt::format("/usr/bin/python3 {}/tests/bench/pose2sim_truth.py {} {} {} {} {} {} {} >/dev/null",
                                            VID2RIG_SOURCE_DIR, (dir / "S00_P00_T01_BalancingTrial_0-100.trc").string(),
                                            (dir / "Calib_qualisys.toml").string(), clip.calibration_name, video->width(),
                                            video->height(), truth_path.string(), clip.facing == Facing::kBack ? "back" : "front");
    if (std::system(command.c_str()) != 0) GTEST_SKIP() << "cannot make the truth: " << command;
    SegmentationOptions options;
    options.max_background_samples = 9;  // fast; the pipeline uses more
    const auto samples = video->Sample(options.max_background_samples);
    ASSERT_TRUE(samples.has_value());
    const auto model = clip.plate ? BackgroundFromPlate(cv::imread((dir / "cam03_background.png").string()), *samples, options)
                                  : BackgroundFromSamples(*samples, options);
    ASSERT_TRUE(model.has_value()) << model.error().message;
    Segmenter segmenter(*model, options);
    cv::Mat frame;
    ASSERT_TRUE(video->Read(&frame));
    const Silhouette silhouette = segmenter.Segment(frame);
    ASSERT_TRUE(silhouette.found);
    const FrameUsability usability = AssessFirstFrame(silhouette.mask, {});
    const auto pose = LocateFirstFrameJoints(silhouette.mask, clip.facing, {});
    ASSERT_TRUE(pose.has_value()) << pose.error().message;
    const nlohmann::json truth = nlohmann::json::parse(std::ifstream(truth_path));
    const double scale = std::max(frame.cols, frame.rows);
    double worst = 0;
    std::string worst_joint;
    for (const body::Joint j : body::kTrackedJoints) {
      const auto& t = truth["frames"][0]["2d"][static_cast<int>(j)];
      const double e = cv::norm(cv::Point2d(pose->joint_in_image_px[j]) - cv::Point2d(t[0].get<double>(), t[1].get<double>())) / scale;
      if (e > worst) worst = e, worst_joint = std::string(body::kFileNames[j]);
    }
    std::printf("[ pose2sim    ] %s frame 0 background %-16s usable %d (%s) worst joint %-15s %.2f %% of max(w, h)\n",
                clip.name, model->method.c_str(), usability.usable, usability.reason.c_str(), worst_joint.c_str(), 100 * worst);
    EXPECT_LT(100 * worst, 10.0) << worst_joint;
  }
}

}  // namespace
}  // namespace vid2rig
