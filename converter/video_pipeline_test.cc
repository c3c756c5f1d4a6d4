// End to end: a figure with known joints is rendered (vid2rig's own synth), converted by the whole
// video pipeline, and compared with its truth. Thresholds are ones a broken tracker or a wrong depth
// sign fails: the tracked 2D error, PA-MPJPE, depth that must beat flat z = 0, and the sides of bent
// knees and elbows.
#include "converter/video_pipeline.h"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <functional>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "converter/eval.h"
#include "converter/synth.h"
#include "exporters/test_files.h"
#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"

namespace vid2rig {
namespace {

using namespace body;

// Walking in place with human joint limits: arms hang 20° from the body and swing, elbows and knees
// flex (forearms forward, shanks backward), thighs swing forward.
Take MarchingTake(int frames) {
  Take take;
  take.skeleton = StandardSkeleton(1.75);
  take.subject_height_m = 1.75;
  take.animation.fps = 30;
  take.animation.frame_count = frames;
  for (int f = 0; f < frames; ++f) {
    const float phase = 2 * glm::pi<float>() * f / 30.0f;
    const float left = std::max(0.0f, std::sin(phase)), right = std::max(0.0f, -std::sin(phase));
    take.animation.root_translations_m.push_back(glm::vec3(0, 0.6f * 1.75f, 0));
    std::array<glm::quat, kJointCount> q;
    q.fill(glm::identity<glm::quat>());
    const glm::vec3 x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
    q[kLeftShoulder] = glm::angleAxis(-0.5f * right, x) * glm::angleAxis(glm::radians(-70.f), z);
    q[kRightShoulder] = glm::angleAxis(-0.5f * left, x) * glm::angleAxis(glm::radians(70.f), z);
    q[kLeftElbow] = glm::angleAxis(0.2f + 1.0f * right, -y);
    q[kRightElbow] = glm::angleAxis(0.2f + 1.0f * left, y);
    q[kLeftHip] = glm::angleAxis(-0.8f * left, x);
    q[kRightHip] = glm::angleAxis(-0.8f * right, x);
    q[kLeftKnee] = glm::angleAxis(1.2f * left, x);
    q[kRightKnee] = glm::angleAxis(1.2f * right, x);
    take.animation.local_rotations.insert(take.animation.local_rotations.end(), q.begin(), q.end());
  }
  return take;
}

struct RenderedClip {
  std::string frames_pattern;
  std::string plate_path;
  SynthTruth truth;
};

// Renders the take as a lossless PNG sequence plus its clean plate.
RenderedClip Render(const Take& take, const SynthOptions& options, const std::filesystem::path& folder) {
  Expected<Take> synth_take = MakeSynthTake(take, options);
  EXPECT_TRUE(synth_take) << synth_take.error().message;
  SynthRenderer renderer(options, MakeRoomBackground(options));
  RenderedClip clip;
  clip.truth = MakeSynthTruthHeader(options, renderer.camera());
  clip.frames_pattern = (folder / "%04d.png").string();
  clip.plate_path = (folder / "plate.png").string();
  cv::imwrite(clip.plate_path, renderer.BackgroundPlate());
  const Status status = RenderSynthTake(*synth_take, renderer, [&](const SynthFrame& frame) -> Status {
    cv::imwrite(fmt::format("{}/{:04d}.png", folder.string(), frame.index), frame.image_bgr);
    clip.truth.joints_in_image_px.push_back(frame.joints_in_image_px);
    clip.truth.joints_in_world_m.push_back(frame.joints_in_world_m);
    return {};
  });
  EXPECT_TRUE(status);
  return clip;
}

EvalResult ResultOf(const VideoConvertReport& report) {
  EvalResult result;
  result.fps = 30;
  result.joints_in_world_m = report.poses_3d;
  for (const Pose2D& pose : report.poses_2d) {
    JointsInImage joints;
    for (int j = 0; j < kJointCount; ++j) joints[j] = cv::Point2d(pose.joint_in_image_px[j]);
    result.joints_in_image_px.push_back(joints);
  }
  return result;
}

class VideoPipeline : public ::testing::Test {
 protected:
  // `edit` may change the rendered frames on disk before the conversion.
  void Convert(const SynthOptions& synth, int frames, const std::function<void(const RenderedClip&)>& edit = {},
               const LiftOptions& lift = {}, bool live = false) {
    clip_ = Render(MarchingTake(frames), synth, folder_.path());
    if (edit) edit(clip_);
    VideoConvertOptions options;
    options.lift = lift;
    options.video.live = live;
    options.input = clip_.frames_pattern;
    options.facing = "front";
    options.background_path = clip_.plate_path;
    options.progress = progress_;
    auto take = ConvertVideo(options, &report_);
    ASSERT_TRUE(take) << take.error().message;
    take_ = std::move(*take);
    auto scores = Evaluate(clip_.truth, ResultOf(report_));
    ASSERT_TRUE(scores) << scores.error().message;
    scores_ = *scores;
  }
  std::function<void(std::string_view, int64_t, int64_t)> progress_;
  vid2rig::testing::ScratchFolder folder_;
  RenderedClip clip_;
  VideoConvertReport report_;
  Take take_;
  EvalReport scores_;
};

// Progress for the command line's terminal line: each stage in order, and the tracking counted frame by
// frame up to the clip's length.
TEST_F(VideoPipeline, ReportsItsProgressStageByStage) {
  std::vector<std::string> stages;
  std::vector<int64_t> tracked;
  int64_t total = 0;
  progress_ = [&](std::string_view stage, int64_t done, int64_t of) {
    if (stages.empty() || stages.back() != stage) stages.emplace_back(stage);
    if (stage == "tracking") tracked.push_back(done), total = of;
  };
  SynthOptions synth;
  synth.width_px = 320;
  synth.height_px = 240;
  Convert(synth, 12);
  EXPECT_EQ(stages, (std::vector<std::string>{"background", "finding the first frame", "tracking", "depth"}));
  const int frames = report_.frames;
  ASSERT_EQ(static_cast<int>(tracked.size()), frames - 1);  // each frame after the first, where joints are placed
  for (size_t i = 0; i < tracked.size(); ++i) EXPECT_EQ(tracked[i], static_cast<int64_t>(i) + 2);
  EXPECT_EQ(total, frames);
}

TEST_F(VideoPipeline, MarchingFigureIsTrackedAndLifted) {
  SynthOptions synth;
  synth.width_px = 480;
  synth.height_px = 360;
  Convert(synth, 60);
  const int frames = static_cast<int>(clip_.truth.joints_in_world_m.size());
  EXPECT_EQ(report_.frames, frames);
  EXPECT_EQ(take_.animation.frame_count, frames);  // one rig frame per video frame
  EXPECT_EQ(report_.first_frame, 0);
  EXPECT_EQ(report_.segmentation_method, "plate");
  // Measured (sixteenth session): 2D mean 0.66 %, p95 2.03 %, PA-MPJPE 46.1 mm, with z = 0 59.4 mm (p95
  // 2.10 % and 46.0 mm while image sequences were read at OpenCV's 1 fps, unsmoothed). The bounds are
  // those plus about 20 %.
  std::printf("measured: 2D mean %.2f %%, p95 %.2f %%, PA-MPJPE %.1f mm, MPJPE %.1f mm\n", scores_.err2d_mean_pct,
              scores_.err2d_p95_pct, scores_.pa_mpjpe_mm, scores_.mpjpe_mm);
  // 2D: the tracker follows the joints. One that stands still (the first frame's joints held) scores
  // 1.01 % and 4.27 %, and fails these.
  EXPECT_LT(scores_.err2d_mean_pct, 0.8);
  EXPECT_LT(scores_.err2d_p95_pct, 2.5);
  // 3D: the abdomen is the root at z = 0 and bone lengths are constant.
  EXPECT_LT(scores_.root_abs_z_max_m, 1e-6);
  const auto world = AllJointPositions(take_.skeleton, take_.animation);
  for (int f = 0; f < frames; ++f) EXPECT_NEAR(world[f * kJointCount + kAbdomen].z, 0, 1e-5);
  EXPECT_LT(scores_.pa_mpjpe_mm, 55);
  // Depth recovery must help: the same joints with every z = 0 score worse (every z negated, as a mutation
  // of the lift: 78.7 mm).
  auto flat = Evaluate(clip_.truth, WithFlatDepth(ResultOf(report_)));
  ASSERT_TRUE(flat) << flat.error().message;
  std::printf("with z = 0: PA-MPJPE %.1f mm, MPJPE %.1f mm\n", flat->pa_mpjpe_mm, flat->mpjpe_mm);
  EXPECT_LT(scores_.pa_mpjpe_mm, 0.85 * flat->pa_mpjpe_mm);
  EXPECT_LT(scores_.mpjpe_mm, flat->mpjpe_mm);
}

// The march bends the shanks only 23 degrees out of the image plane: inside the default limb noise margin
// (9 cm, set for the noisier tracks of the shared clips; even 2 cm flattens them, since the tracked shank
// is a little long), which gives them no depth at all. This test is about the signs, so the margin is off.
TEST_F(VideoPipeline, DepthSignsPutShanksBehindAndForearmsInFront) {
  SynthOptions synth;
  synth.width_px = 480;
  synth.height_px = 360;
  LiftOptions lift;
  lift.limb_noise_margin_m = 0.0;
  Convert(synth, 60, {}, lift);
  int knee_frames = 0, knee_right = 0, elbow_frames = 0, elbow_right = 0;
  for (size_t f = 0; f < clip_.truth.joints_in_world_m.size(); ++f) {
    const Pose3D& truth = clip_.truth.joints_in_world_m[f];
    const Pose3D& lifted = report_.poses_3d[f];
    for (auto [knee, ankle] : {std::pair{kLeftKnee, kLeftAnkle}, std::pair{kRightKnee, kRightAnkle}}) {
      if (truth[ankle].z - truth[knee].z < -0.15) {  // clearly bent backward in the truth
        ++knee_frames;
        knee_right += lifted[ankle].z < lifted[knee].z;
      }
    }
    for (auto [elbow, wrist] : {std::pair{kLeftElbow, kLeftWrist}, std::pair{kRightElbow, kRightWrist}}) {
      if (truth[wrist].z - truth[elbow].z > 0.12) {  // clearly flexed forward in the truth
        ++elbow_frames;
        elbow_right += lifted[wrist].z > lifted[elbow].z;
      }
    }
  }
  ASSERT_GT(knee_frames, 10);
  ASSERT_GT(elbow_frames, 10);
  EXPECT_GE(knee_right, 0.9 * knee_frames);
  EXPECT_GE(elbow_right, 0.9 * elbow_frames);
}

// The person leaves the picture for frames 25-34 (those frames show only the background) and comes back:
// the conversion goes on, warns with the frame range, holds the joints with low confidence, and picks the
// person up again afterwards.
TEST_F(VideoPipeline, PersonLostMidClipIsHeldWarnedAndReacquired) {
  SynthOptions synth;
  synth.width_px = 480;
  synth.height_px = 360;
  constexpr int kFirstLost = 25, kLastLost = 34;
  Convert(synth, 60, [&](const RenderedClip& clip) {
    const cv::Mat plate = cv::imread(clip.plate_path);
    for (int f = kFirstLost; f <= kLastLost; ++f) cv::imwrite(fmt::format(fmt::runtime(
        std::filesystem::path(clip.frames_pattern).parent_path().string() + "/{:04d}.png"), f), plate);
  });
  const int frames = static_cast<int>(clip_.truth.joints_in_image_px.size());  // with the synth's lead-in
  ASSERT_GT(frames, kLastLost + 20);
  EXPECT_EQ(report_.frames, frames);
  EXPECT_EQ(take_.animation.frame_count, frames);
  const std::string expected = fmt::format("frames {}-{}: person lost", kFirstLost, kLastLost);
  bool warned = false;
  for (const std::string& w : report_.warnings) warned |= w.find(expected) != std::string::npos;
  EXPECT_TRUE(warned) << "no warning '" << expected << "'";
  double confidence_lost = 0, confidence_seen = 0;
  int lost = 0, seen = 0;
  for (int f = 0; f < frames; ++f) {
    for (int j : kTrackedJoints) {
      const double c = report_.poses_2d[f].confidence[j];
      if (f >= kFirstLost && f <= kLastLost) confidence_lost += c, ++lost;
      else if (f < kFirstLost) confidence_seen += c, ++seen;
    }
  }
  EXPECT_LT(confidence_lost / lost, 0.25);
  EXPECT_LT(confidence_lost / lost, 0.5 * confidence_seen / seen);
  // Back on the person within a few frames of its return: the 2D error of the last 15 frames stays low
  // (measured 0.75 %; the joints held where the person was lost score 2.45 %, since the figure marches on
  // the spot).
  double error_px = 0;
  int count = 0;
  for (int f = frames - 15; f < frames; ++f) {
    for (int j : kTrackedJoints) {
      const cv::Point2d truth = clip_.truth.joints_in_image_px[f][j];
      error_px += cv::norm(cv::Point2d(report_.poses_2d[f].joint_in_image_px[j]) - truth), ++count;
    }
  }
  const double last_frames_pct = error_px / count / std::max(synth.width_px, synth.height_px) * 100;
  std::printf("measured: last 15 frames' 2D error %.2f %%\n", last_frames_pct);
  EXPECT_LT(last_frames_pct, 1.0);
}

// A live stream is read once: no background sampled ahead, no scan for the first frame through a second
// reader (a camera opened twice gives two different streams). Its first usable frame is found as the frames
// come, and the frames before it are tracked backward as for a file.
TEST_F(VideoPipeline, LiveStreamFindsItsFirstFrameInOnePass) {
  SynthOptions synth;
  synth.width_px = 480;
  synth.height_px = 360;
  constexpr int kHidden = 6;  // the person walks in on frame 6
  const auto hide_start = [&](const RenderedClip& clip) {
    const cv::Mat plate = cv::imread(clip.plate_path);
    for (int f = 0; f < kHidden; ++f) cv::imwrite(fmt::format(fmt::runtime(
        std::filesystem::path(clip.frames_pattern).parent_path().string() + "/{:04d}.png"), f), plate);
  };
  std::vector<std::string> stages;
  progress_ = [&](std::string_view stage, int64_t, int64_t) {
    if (stages.empty() || stages.back() != stage) stages.emplace_back(stage);
  };
  Convert(synth, 40, hide_start, {}, /*live=*/true);
  const int frames = static_cast<int>(clip_.truth.joints_in_image_px.size());
  EXPECT_EQ(report_.first_frame, kHidden);
  // The terminal line says what it waits for: not "background" while the person has not come in.
  EXPECT_EQ(stages, (std::vector<std::string>{"background", "finding the first frame", "tracking", "tracking back",
                                              "depth"}));
  EXPECT_EQ(report_.frames, frames);
  EXPECT_EQ(take_.animation.frame_count, frames);
  EXPECT_EQ(report_.segmentation_method, "plate");
  // Nothing was sampled ahead to calibrate the plate's noise.
  EXPECT_NE(report_.background_note.find("no frames to calibrate"), std::string::npos) << report_.background_note;
  double error_px = 0;
  int count = 0;
  for (int f = kHidden; f < frames; ++f) {
    for (int j : kTrackedJoints) {
      error_px += cv::norm(cv::Point2d(report_.poses_2d[f].joint_in_image_px[j]) - clip_.truth.joints_in_image_px[f][j]);
      ++count;
    }
  }
  // Measured 0.63 %; the first tracked pose held through the clip scores 1.03 %.
  const double after_pct = error_px / count / std::max(synth.width_px, synth.height_px) * 100;
  std::printf("measured: 2D error from frame %d on %.2f %%\n", kHidden, after_pct);
  EXPECT_LT(after_pct, 0.8);
}

TEST(VideoPipelineErrors, RefusesMissingAndTooShortInput) {
  vid2rig::testing::ScratchFolder folder;
  VideoConvertOptions options;
  VideoConvertReport report;
  options.input = (folder / "missing.mp4").string();
  EXPECT_EQ(ConvertVideo(options, &report).error().kind, ErrorKind::kInput);
  cv::imwrite((folder / "0000.png").string(), cv::Mat(120, 160, CV_8UC3, cv::Scalar(90, 90, 90)));
  options.input = (folder / "%04d.png").string();
  const auto one_frame = ConvertVideo(options, &report);
  ASSERT_FALSE(one_frame);
  EXPECT_EQ(one_frame.error().kind, ErrorKind::kInput);
}

// The bundled sample piped in live: its MP4 index is at the end, so FFmpeg decodes no frame as it comes.
// That is an unreadable input (exit 3) that says how to fix it, not "no person in view" (exit 4).
TEST(VideoPipelineErrors, ALiveStreamWithNoDecodableFrameIsAnInputError) {
  vid2rig::testing::ScratchFolder folder;
  const std::filesystem::path fifo = folder / "walk.mp4";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::filesystem::path sample = std::filesystem::path(VID2RIG_SOURCE_DIR) / "samples" / "walk.mp4";
  std::ifstream in(sample, std::ios::binary);
  const std::string bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  // What the test is about: the index (moov) after the frames (mdat). A sample re-encoded with faststart
  // would decode from a pipe, and this test would then say so here rather than fail below.
  ASSERT_NE(bytes.find("moov"), std::string::npos);
  ASSERT_LT(bytes.find("mdat"), bytes.find("moov")) << "samples/walk.mp4 now has its index first";
  // The writer end: opens without blocking (retrying while no reader is there), so it can always be told to
  // stop; then writes what the reader takes before it closes the pipe.
  const auto previous = std::signal(SIGPIPE, SIG_IGN);
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    int fd = -1;
    while (!stop && (fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK)) < 0 && errno == ENXIO) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (fd < 0) return;
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
    for (size_t at = 0; at < bytes.size();) {
      const ssize_t n = ::write(fd, bytes.data() + at, bytes.size() - at);
      if (n <= 0) break;  // EPIPE: the reader has gone
      at += static_cast<size_t>(n);
    }
    ::close(fd);
  });
  VideoConvertOptions options;
  options.input = fifo.string();
  options.video.live = true;
  VideoConvertReport report;
  const auto result = ConvertVideo(options, &report);
  stop = true;
  writer.join();
  std::signal(SIGPIPE, previous);
  ASSERT_FALSE(result);
  EXPECT_EQ(result.error().kind, ErrorKind::kInput) << result.error().message;
  EXPECT_NE(result.error().message.find("-movflags +faststart"), std::string::npos) << result.error().message;
}

TEST(VideoPipelineErrors, EmptySceneIsNoPerson) {
  vid2rig::testing::ScratchFolder folder;
  SynthOptions synth;
  synth.width_px = 160;
  synth.height_px = 120;
  const cv::Mat room = MakeRoomBackground(synth);
  for (int f = 0; f < 6; ++f) cv::imwrite(fmt::format("{}/{:04d}.png", folder.path().string(), f), room);
  VideoConvertOptions options;
  options.input = (folder / "%04d.png").string();
  VideoConvertReport report;
  const auto result = ConvertVideo(options, &report);
  ASSERT_FALSE(result);
  EXPECT_EQ(result.error().kind, ErrorKind::kNoPerson);
}

}  // namespace
}  // namespace vid2rig
