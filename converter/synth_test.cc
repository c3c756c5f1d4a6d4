#include "converter/synth.h"

#include <cmath>
#include <sstream>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "skeleton/anthropometry.h"
#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

using namespace body;

SynthOptions SmallClipOptions() {
  SynthOptions options;
  options.hold_frames = 4;
  options.blend_frames = 4;
  options.seed = 7;
  return options;
}

// 4 hold + 4 blend + 12 mocap frames of a random smooth body-model take, rendered in memory.
std::vector<SynthFrame> RenderClip(const SynthOptions& options, const Take& mocap) {
  const Take take = MakeSynthTake(mocap, options).value();
  const SynthRenderer renderer(options, MakeRoomBackground(options));
  std::vector<SynthFrame> frames;
  const Status status = RenderSynthTake(take, renderer, [&](const SynthFrame& frame) -> Status {
    SynthFrame copy = frame;
    copy.image_bgr = frame.image_bgr.clone();
    copy.part_ids = frame.part_ids.clone();
    frames.push_back(std::move(copy));
    return {};
  });
  EXPECT_TRUE(status.has_value());
  return frames;
}

const std::vector<SynthFrame>& DefaultClip() {
  static const std::vector<SynthFrame> frames =
      RenderClip(SmallClipOptions(), testing::SmoothRandomBodyTake(12, 0.35, /*seed=*/3));
  return frames;
}

cv::Vec3f Bilinear(const cv::Mat& image, const cv::Point2d& p) {
  cv::Mat patch;
  cv::getRectSubPix(image, cv::Size(1, 1), cv::Point2f(p), patch, CV_32F);
  return patch.at<cv::Vec3f>(0, 0);
}

TEST(Synth, RendersEveryFrameWithTheRequestedSize) {
  const std::vector<SynthFrame>& frames = DefaultClip();
  ASSERT_EQ(frames.size(), 20u);
  for (const SynthFrame& frame : frames) {
    EXPECT_EQ(frame.image_bgr.size(), cv::Size(640, 480));
    EXPECT_EQ(frame.image_bgr.type(), CV_8UC3);
    EXPECT_EQ(frame.part_ids.size(), cv::Size(640, 480));
  }
}

TEST(Synth, EveryJointFallsOnTheFigure) {
  for (const SynthFrame& frame : DefaultClip()) {
    for (int j = 0; j < kJointCount; ++j) {
      const cv::Point pixel(cvRound(frame.joints_in_image_px[j].x), cvRound(frame.joints_in_image_px[j].y));
      ASSERT_TRUE(cv::Rect(0, 0, 640, 480).contains(pixel)) << "frame " << frame.index << " joint " << j;
      EXPECT_GT(frame.part_ids.at<uchar>(pixel), 0) << "frame " << frame.index << " joint " << kFileNames[j];
    }
  }
}

TEST(Synth, FigureHeightMatchesPixelsPerMetre) {
  const SynthOptions options = SmallClipOptions();
  const SynthFrame& hold = DefaultClip()[0];
  cv::Rect figure = cv::boundingRect(hold.part_ids > 0);
  const double ppm = MakeSynthCamera(options).pixels_per_metre;
  EXPECT_NEAR(ppm, 0.78 * 480 / 1.75, 1e-9);
  // Head top to shoe sole is the standing height (within the shoe and hair shapes).
  EXPECT_NEAR(figure.height, ppm * options.subject_height_m, 0.03 * ppm * options.subject_height_m);
  // The truth 3D stands on the floor: the hold pose's ankles at the standing ankle height.
  EXPECT_NEAR(hold.joints_in_world_m[kLeftAnkle].y, anthropometry::kAnkle * 1.75, 1e-3);
  EXPECT_NEAR(hold.joints_in_world_m[kHead].y - hold.joints_in_world_m[kLeftAnkle].y,
              (anthropometry::kHeadCentre - anthropometry::kAnkle) * 1.75, 0.01);
}

TEST(Synth, TextureMovesWithTheForearm) {
  // Between two mocap frames, map each forearm pixel by its (along, across) place on the bone: the
  // image there must match, while the same pixel unmoved must not.
  const std::vector<SynthFrame>& frames = DefaultClip();
  const SynthFrame& a = frames[10];
  const SynthFrame& b = frames[12];
  const int forearm_id = 1 + 4;  // parts: torso, neck, head, left upper arm, left forearm, ...
  const cv::Point2d ea = a.joints_in_image_px[kLeftElbow], wa = a.joints_in_image_px[kLeftWrist];
  const cv::Point2d eb = b.joints_in_image_px[kLeftElbow], wb = b.joints_in_image_px[kLeftWrist];
  const cv::Point2d da = wa - ea, db = wb - eb;
  ASSERT_GT(cv::norm(da), 20);
  const cv::Point2d na = cv::Point2d(-da.y, da.x) / cv::norm(da), nb = cv::Point2d(-db.y, db.x) / cv::norm(db);
  double warped = 0, unwarped = 0, moved_px = 0;
  int count = 0;
  for (int y = 0; y < a.image_bgr.rows; ++y) {
    for (int x = 0; x < a.image_bgr.cols; ++x) {
      if (a.part_ids.at<uchar>(y, x) != forearm_id) continue;
      const cv::Point2d p(x, y);
      const double t = (p - ea).dot(da) / da.dot(da), across = (p - ea).dot(na);
      if (t < 0.2 || t > 0.8 || std::abs(across) > 3) continue;
      const cv::Point2d q = eb + t * db + across * nb;
      if (b.part_ids.at<uchar>(cv::Point(cvRound(q.x), cvRound(q.y))) != forearm_id) continue;
      if (b.part_ids.at<uchar>(y, x) == forearm_id) continue;  // the unmoved pixel must have left the part
      const cv::Vec3f pa = a.image_bgr.at<cv::Vec3b>(y, x);
      warped += cv::norm(pa - Bilinear(b.image_bgr, q), cv::NORM_L1) / 3;
      unwarped += cv::norm(pa - cv::Vec3f(b.image_bgr.at<cv::Vec3b>(y, x)), cv::NORM_L1) / 3;
      moved_px += cv::norm(q - p);
      ++count;
    }
  }
  ASSERT_GT(count, 30);
  warped /= count, unwarped /= count, moved_px /= count;
  EXPECT_GT(moved_px, 3);
  EXPECT_LT(warped, 9) << "unwarped " << unwarped;
  EXPECT_GT(unwarped, 3 * warped);
}

TEST(Synth, HoldFramesAreIdenticalAndSymmetric) {
  const std::vector<SynthFrame>& frames = DefaultClip();
  const double centre_x = 320;
  for (int f = 0; f < 4; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      EXPECT_EQ(frames[f].joints_in_image_px[j], frames[0].joints_in_image_px[j]);
      EXPECT_EQ(frames[f].joints_in_world_m[j], frames[0].joints_in_world_m[j]);
    }
    EXPECT_EQ(cv::countNonZero(frames[f].part_ids != frames[0].part_ids), 0);
  }
  const auto& p = frames[0].joints_in_image_px;
  for (Joint j : {kAbdomen, kChest, kNeck, kHead}) EXPECT_NEAR(p[j].x, centre_x, 1.0) << kFileNames[j];
  const std::pair<Joint, Joint> pairs[] = {{kLeftShoulder, kRightShoulder}, {kLeftElbow, kRightElbow},
                                           {kLeftWrist, kRightWrist},       {kLeftHip, kRightHip},
                                           {kLeftKnee, kRightKnee},         {kLeftAnkle, kRightAnkle}};
  for (auto [left, right] : pairs) {
    EXPECT_NEAR(p[left].x - centre_x, centre_x - p[right].x, 1.0) << kFileNames[left];
    EXPECT_NEAR(p[left].y, p[right].y, 1.0) << kFileNames[left];
    EXPECT_GT(p[left].x, centre_x) << "a subject facing the camera has its left on the image's right";
  }
  // The silhouette mirrors onto itself (the figure is centred on x = 320 = pixel edge 320).
  cv::Mat figure = frames[0].part_ids > 0, mirrored;
  cv::flip(figure, mirrored, 1);  // pixel x -> 639 - x
  cv::Mat shifted = cv::Mat::zeros(figure.size(), CV_8U);
  mirrored(cv::Rect(0, 0, 639, 480)).copyTo(shifted(cv::Rect(1, 0, 639, 480)));  // -> 640 - x
  const double overlap = cv::countNonZero(figure & shifted), both = cv::countNonZero(figure | shifted);
  EXPECT_GT(overlap / both, 0.97);
  // The arms hang at the requested angle from the body.
  const cv::Point2d arm = p[kLeftWrist] - p[kLeftShoulder];
  EXPECT_NEAR(std::atan2(arm.x, arm.y) * 180 / M_PI, SmallClipOptions().arm_angle_deg, 0.5);
}

TEST(Synth, YawNarrowsTheShouldersByItsCosine) {
  SynthOptions options = SmallClipOptions();
  options.hold_frames = 1;
  options.blend_frames = 0;
  options.max_frames = 1;
  const Take mocap = testing::SmoothRandomBodyTake(2, 0.2, 5);
  const SynthFrame front = RenderClip(options, mocap)[0];
  options.yaw_deg = 45;
  const SynthFrame turned = RenderClip(options, mocap)[0];
  auto width = [](const SynthFrame& f) { return f.joints_in_image_px[kLeftShoulder].x - f.joints_in_image_px[kRightShoulder].x; };
  EXPECT_NEAR(width(turned) / width(front), std::cos(M_PI / 4), 0.005);
  // Truth 3D does not depend on the camera.
  EXPECT_EQ(front.joints_in_world_m[kLeftWrist], turned.joints_in_world_m[kLeftWrist]);
}

TEST(Synth, PerspectiveMatchesOrthoScaleAtTheStartDistance) {
  SynthOptions options = SmallClipOptions();
  options.camera = SynthCameraKind::kPerspective;
  options.distance_m = 6;
  const SynthCamera camera = MakeSynthCamera(options);
  // A point on the start plane (z = 0) at the pivot height lands on the image centre; 1 m right is ppm px.
  EXPECT_NEAR(camera.Project({0, 0.875, 0}).x, 320, 1e-9);
  EXPECT_NEAR(camera.Project({1, 0.875, 0}).x - 320, camera.pixels_per_metre, 1e-9);
  // Nearer is bigger: 1 m toward the camera at 6 m scales by 6 / 5.
  EXPECT_NEAR(camera.Project({1, 0.875, 1}).x - 320, camera.pixels_per_metre * 6 / 5, 1e-9);
  const SynthFrame frame = RenderClip(options, testing::SmoothRandomBodyTake(3, 0.2, 5))[0];
  const cv::Rect figure = cv::boundingRect(frame.part_ids > 0);
  EXPECT_NEAR(figure.height, camera.pixels_per_metre * 1.75, 0.04 * camera.pixels_per_metre * 1.75);
}

TEST(Synth, MocapIsTurnedToFaceTheCameraAndScaled) {
  // A take that starts facing +X, recorded at 120 fps for a 1.5 m subject.
  Take mocap = testing::SmoothRandomBodyTake(24, 0.2, 11, /*height_m=*/1.5);
  mocap.animation.fps = 120;
  const glm::quat turn = glm::angleAxis(glm::radians(90.f), glm::vec3(0, 1, 0));
  for (int f = 0; f < mocap.animation.frame_count; ++f) {
    glm::quat& root = mocap.animation.local_rotations[static_cast<size_t>(f) * kJointCount];
    root = turn * root;
    mocap.animation.root_translations_m[f] = turn * mocap.animation.root_translations_m[f];
  }
  SynthOptions options = SmallClipOptions();
  const Take take = MakeSynthTake(mocap, options).value();
  // 23 frames at 120 fps span 0.19 s: 6 frames at 30 fps, after the hold and the blend.
  EXPECT_EQ(take.animation.frame_count, 4 + 4 + 6);
  EXPECT_EQ(take.animation.fps, 30);
  const std::vector<glm::vec3> positions = AllJointPositions(take.skeleton, take.animation);
  const glm::vec3* first_mocap = &positions[8 * kJointCount];
  const glm::vec3 lateral = first_mocap[kLeftHip] - first_mocap[kRightHip];
  EXPECT_GT(lateral.x, 0.8f * glm::length(lateral)) << "left hip should be at +X when facing +Z";
  EXPECT_NEAR(first_mocap[kAbdomen].x, 0, 1e-4);
  EXPECT_NEAR(first_mocap[kAbdomen].z, 0, 1e-4);
  // Scaled to 1.75 m: the thigh grows by 1.75 / 1.5.
  const double thigh_m = glm::length(positions[kLeftKnee] - positions[kLeftHip]);
  EXPECT_NEAR(thigh_m, anthropometry::kThigh * 1.75, 0.01);
  // Rigid bones over the whole clip.
  for (int f = 0; f < take.animation.frame_count; ++f) {
    const glm::vec3* p = &positions[f * kJointCount];
    EXPECT_NEAR(glm::length(p[kLeftKnee] - p[kLeftHip]), thigh_m, 1e-4);
  }
}

// The largest distance any joint moves from one frame of the take to the next, from frame `first` on,
// metres.
double LargestStepM(const Take& take, int first) {
  const std::vector<glm::vec3> p = AllJointPositions(take.skeleton, take.animation);
  double largest = 0;
  for (int f = first + 1; f < take.animation.frame_count; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      largest = std::max(largest, double(glm::length(p[f * kJointCount + j] - p[(f - 1) * kJointCount + j])));
    }
  }
  return largest;
}

// CMU's BVH conversions start with a T-pose frame before the motion.
Take WithLeadingTPose(Take take) {
  Animation& a = take.animation;
  a.root_translations_m.insert(a.root_translations_m.begin(), a.root_translations_m.front());
  a.local_rotations.insert(a.local_rotations.begin(), kJointCount, glm::quat(1, 0, 0, 0));
  ++a.frame_count;
  return take;
}

TEST(Synth, ALeadingReferencePoseIsDroppedNotBlendedInto) {
  const Take motion = testing::SmoothRandomBodyTake(24, 0.35, /*seed=*/5);
  const Take with_t_pose = WithLeadingTPose(motion);
  EXPECT_EQ(LeadingReferenceFrames(motion), 0);
  EXPECT_EQ(LeadingReferenceFrames(with_t_pose), 1);

  const SynthOptions options = SmallClipOptions();
  const Take plain = MakeSynthTake(motion, options).value();
  const Take dropped = MakeSynthTake(with_t_pose, options).value();
  EXPECT_EQ(dropped.animation.frame_count, plain.animation.frame_count);
  const int mocap_start = options.hold_frames + options.blend_frames;
  EXPECT_NEAR(LargestStepM(dropped, 0), LargestStepM(plain, 0), 1e-4);
  EXPECT_NEAR(LargestStepM(dropped, mocap_start), LargestStepM(plain, mocap_start), 1e-4);
  // Kept (--skip 0), the figure blends into the T-pose and snaps from it to the motion in one frame.
  SynthOptions keep = options;
  keep.skip_frames = 0;
  const Take snapped = MakeSynthTake(with_t_pose, keep).value();
  EXPECT_GT(LargestStepM(snapped, mocap_start), 5 * LargestStepM(plain, mocap_start));
  // Skipping the whole mocap is refused, not clamped.
  SynthOptions all = options;
  all.skip_frames = with_t_pose.animation.frame_count;
  const Expected<Take> none = MakeSynthTake(with_t_pose, all);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().kind, ErrorKind::kUsage);
}

TEST(Synth, TruthRoundTripsThroughJson) {
  SynthOptions options = SmallClipOptions();
  SynthTruth truth = MakeSynthTruthHeader(options, MakeSynthCamera(options));
  for (const SynthFrame& frame : DefaultClip()) {
    truth.joints_in_image_px.push_back(frame.joints_in_image_px);
    truth.joints_in_world_m.push_back(frame.joints_in_world_m);
  }
  std::stringstream json;
  ASSERT_TRUE(WriteSynthTruth(truth, json).has_value());
  const SynthTruth read = ReadSynthTruth(json).value();
  EXPECT_EQ(read.width_px, 640);
  EXPECT_EQ(read.height_px, 480);
  EXPECT_EQ(read.camera, "ortho");
  EXPECT_EQ(read.start_frames, 4);
  EXPECT_NEAR(read.pixels_per_metre, truth.pixels_per_metre, 1e-9);
  ASSERT_EQ(read.joints_in_world_m.size(), truth.joints_in_world_m.size());
  for (size_t f = 0; f < truth.joints_in_world_m.size(); ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      EXPECT_NEAR(read.joints_in_image_px[f][j].x, truth.joints_in_image_px[f][j].x, 6e-4);
      EXPECT_NEAR(read.joints_in_world_m[f][j].y, truth.joints_in_world_m[f][j].y, 6e-6);
    }
  }
  std::stringstream broken("{\"fps\": 30}");
  EXPECT_FALSE(ReadSynthTruth(broken).has_value());
}

TEST(Synth, OptionsAreChecked) {
  SynthOptions options;
  EXPECT_TRUE(options.Check().has_value());
  options.width_px = 641;
  EXPECT_FALSE(options.Check().has_value());
  options = SynthOptions();
  options.camera = SynthCameraKind::kPerspective;
  options.distance_m = 1;
  EXPECT_FALSE(options.Check().has_value());
  options = SynthOptions();
  options.noise_sigma = -1;
  EXPECT_FALSE(options.Check().has_value());
}

TEST(Synth, BackgroundPlateHasTheNoiseButNoFigure) {
  SynthOptions options = SmallClipOptions();
  const cv::Mat room = MakeRoomBackground(options);
  const SynthRenderer renderer(options, room);
  const cv::Mat plate = renderer.BackgroundPlate();
  cv::Mat difference;
  cv::absdiff(plate, room, difference);
  const cv::Scalar mean = cv::mean(difference);
  // |N(0, 2)| has mean 2 sqrt(2 / pi) = 1.6 levels.
  EXPECT_NEAR(mean[0], 1.6, 0.3);
  // Same room as the frames: away from the figure a frame matches the plate up to noise.
  const SynthFrame& frame = DefaultClip()[0];
  cv::Mat frame_difference;
  cv::absdiff(frame.image_bgr, plate, frame_difference);
  EXPECT_LT(cv::mean(frame_difference, frame.part_ids == 0)[0], 3.0);
}

}  // namespace
}  // namespace vid2rig
