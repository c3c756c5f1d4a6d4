// Accuracy regression: small clips rendered from the bundled CMU 05_01 walk (samples/), converted by the
// whole video pipeline and scored like the accuracy report (tests/bench/accuracy.py, docs/accuracy.md).
// Each bound is the level measured when the test was written plus a stated margin, so a change that makes
// the tracker clearly worse fails here before it shows in the report. Depth recovery moves these clips'
// PA-MPJPE by only 4-6 %, inside that margin, so the first two clips must also beat their own joints
// with every z = 0. When a change makes a clip better, lower its bound (and update the measured value in
// the comment).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "converter/eval.h"
#include "converter/synth.h"
#include "converter/video_pipeline.h"
#include "exporters/registry.h"
#include "exporters/test_files.h"

namespace vid2rig {
namespace {

std::filesystem::path SampleMocap() { return std::filesystem::path(VID2RIG_SOURCE_DIR) / "samples" / "cmu_05_01.bvh"; }

struct Bounds {
  double err2d_mean_pct;
  double err2d_p95_pct;
  double pa_mpjpe_mm;
  // The result's PA-MPJPE at most this share of the same joints' with every z = 0 (1: not checked, for a
  // clip where depth recovery hardly moves the score).
  double pa_mpjpe_share_of_flat = 1;
};

// The pipeline's scores as written and with every depth set to 0.
struct Scores {
  EvalReport as_written;
  EvalReport flat;
};

// What a test changes in the body-model take before it is rendered (empty: nothing).
using TakeEdit = std::function<void(Take*)>;

// Renders the sample mocap with `synth` as a lossless PNG sequence plus its plate, converts it with the
// plate and --facing front, and scores the pipeline's own 2D and 3D joints.
Expected<Scores> RenderConvertScore(const SynthOptions& synth, const std::filesystem::path& folder,
                                    const TakeEdit& edit_take = {}) {
  Expected<Take> mocap = ImportFile(SampleMocap(), ImportOptions{});
  if (!mocap) return std::unexpected(mocap.error());
  Expected<Take> take = MakeSynthTake(*mocap, synth);
  if (!take) return std::unexpected(take.error());
  if (edit_take) edit_take(&*take);
  const SynthRenderer renderer(synth, MakeRoomBackground(synth));
  SynthTruth truth = MakeSynthTruthHeader(synth, renderer.camera());
  const std::string plate = (folder / "plate.png").string();
  cv::imwrite(plate, renderer.BackgroundPlate());
  const Status rendered = RenderSynthTake(*take, renderer, [&](const SynthFrame& frame) -> Status {
    cv::imwrite(fmt::format("{}/{:04d}.png", folder.string(), frame.index), frame.image_bgr);
    truth.joints_in_image_px.push_back(frame.joints_in_image_px);
    truth.joints_in_world_m.push_back(frame.joints_in_world_m);
    return {};
  });
  if (!rendered) return std::unexpected(rendered.error());

  VideoConvertOptions options;
  options.input = (folder / "%04d.png").string();
  options.facing = "front";
  options.background_path = plate;
  options.subject_height_m = synth.subject_height_m;
  VideoConvertReport report;
  Expected<Take> converted = ConvertVideo(options, &report);
  if (!converted) return std::unexpected(converted.error());

  EvalResult result;
  result.fps = synth.fps;
  result.joints_in_world_m = report.poses_3d;
  for (const Pose2D& pose : report.poses_2d) {
    JointsInImage joints;
    for (int j = 0; j < body::kJointCount; ++j) joints[j] = cv::Point2d(pose.joint_in_image_px[j]);
    result.joints_in_image_px.push_back(joints);
  }
  Expected<EvalReport> as_written = Evaluate(truth, result);
  if (!as_written) return std::unexpected(as_written.error());
  Expected<EvalReport> flat = Evaluate(truth, WithFlatDepth(result));
  if (!flat) return std::unexpected(flat.error());
  return Scores{*as_written, *flat};
}

void ExpectWithin(const SynthOptions& synth, const Bounds& bounds, const TakeEdit& edit_take = {}) {
  if (!std::filesystem::exists(SampleMocap())) GTEST_SKIP() << "samples/cmu_05_01.bvh absent";
  vid2rig::testing::ScratchFolder folder;
  Expected<Scores> both = RenderConvertScore(synth, folder.path(), edit_take);
  ASSERT_TRUE(both) << both.error().message;
  const EvalReport& scores = both->as_written;
  ASSERT_TRUE(scores.has_2d && scores.has_3d);
  EXPECT_EQ(scores.frames_result, scores.frames_truth);
  EXPECT_LT(scores.err2d_mean_pct, bounds.err2d_mean_pct);
  EXPECT_LT(scores.err2d_p95_pct, bounds.err2d_p95_pct);
  EXPECT_LT(scores.pa_mpjpe_mm, bounds.pa_mpjpe_mm);
  if (bounds.pa_mpjpe_share_of_flat < 1) {
    EXPECT_LT(scores.pa_mpjpe_mm, bounds.pa_mpjpe_share_of_flat * both->flat.pa_mpjpe_mm);
    EXPECT_LT(scores.mpjpe_mm, both->flat.mpjpe_mm);
  }
  // For the record when a bound is tuned: the measured values.
  std::printf("measured: 2D mean %.2f %%, p95 %.2f %%, first frame %.2f %%, PA-MPJPE %.1f mm, MPJPE %.1f mm; "
              "with z = 0: PA-MPJPE %.1f mm, MPJPE %.1f mm\n",
              scores.err2d_mean_pct, scores.err2d_p95_pct, scores.err2d_first_frame_max_pct, scores.pa_mpjpe_mm,
              scores.mpjpe_mm, both->flat.pa_mpjpe_mm, both->flat.mpjpe_mm);
}

SynthOptions SmallClip(int frames) {
  SynthOptions synth;
  synth.width_px = 480;
  synth.height_px = 360;
  synth.max_frames = frames;
  return synth;
}

// Bounds: the value measured on 2026-12-15 (the pipeline as of this test's last bound update)
// plus 20 %, enough for platform noise in OpenCV's float code, not for a real regression.
TEST(AccuracyRegression, OrthographicFrontalWalk) {
  SynthOptions synth = SmallClip(60);
  synth.arm_angle_deg = 20;
  // Measured: 2D mean 1.39 %, p95 3.76 %, PA-MPJPE 71.0 mm (first frame 3.78 %, MPJPE 107.1 mm). Until
  // synth dropped CMU's leading T-pose frame, the clip snapped out of it: 2.50 %, 9.40 %, 98.8 mm.
  // With every z = 0 (fifteenth session): PA-MPJPE 74.3 mm (0.956 of it), MPJPE 109.6 mm; every z negated,
  // 78.7 mm (1.06 of it). The PA-MPJPE bound alone lets both through, so depth must also buy at least 2 %
  // over z = 0 (it buys 4.4 %; no depth gives 1, a wrong sign more).
  ExpectWithin(synth, {.err2d_mean_pct = 1.65, .err2d_p95_pct = 4.6, .pa_mpjpe_mm = 86,
                       .pa_mpjpe_share_of_flat = 0.98});
}

TEST(AccuracyRegression, PerspectiveYawedWalkWithRaisedArms) {
  SynthOptions synth = SmallClip(60);
  synth.camera = SynthCameraKind::kPerspective;
  synth.distance_m = 4.5;
  synth.yaw_deg = 15;
  synth.arm_angle_deg = 45;
  synth.seed = 7;
  // Measured: 2D mean 1.68 %, p95 3.91 %, PA-MPJPE 73.0 mm (first frame 3.26 %, MPJPE 105.2 mm; ninth
  // session, with the elbow pull and the two-bound placement; before, 1.70 %, 3.95 %, 74.5 mm); with the
  // T-pose snap 3.06 %, 10.80 %, 114.9 mm. With every z = 0: 77.7 mm (0.940 of it), MPJPE 109.3 mm;
  // every z negated, 86.2 mm (1.11). Depth must buy at least 3 % (it buys 6.0 %).
  ExpectWithin(synth, {.err2d_mean_pct = 2.0, .err2d_p95_pct = 4.7, .pa_mpjpe_mm = 86,
                       .pa_mpjpe_share_of_flat = 0.97});
}

// The take turning about the vertical by a yaw of 0 until frame `from`, growing evenly to `turn_deg` over
// `frames` frames and held there: each frame's step of the root (and the root's orientation) is turned by
// that frame's yaw, so the feet skate far less than if the whole path were swung about one point (the root
// still turns about itself, up to 6 degrees a frame, so a planted foot swings a little).
// The sample walks toward the camera, so 90 degrees has it turn and walk across the image, as the shared
// clip walk-across does.
void TurnTake(int from, int frames, double turn_deg, Take* take) {
  Animation& a = take->animation;
  const int joints = take->skeleton.JointCount();
  glm::vec3 previous_m = a.root_translations_m.empty() ? glm::vec3(0) : a.root_translations_m[0];
  for (int f = 0; f < a.frame_count; ++f) {
    const double share = std::clamp(static_cast<double>(f - from) / frames, 0.0, 1.0);
    const glm::quat yaw = glm::angleAxis(static_cast<float>(share * turn_deg * M_PI / 180), glm::vec3(0, 1, 0));
    const glm::vec3 step_m = a.root_translations_m[f] - previous_m;
    previous_m = a.root_translations_m[f];
    a.root_translations_m[f] = (f == 0 ? previous_m : a.root_translations_m[f - 1]) + yaw * step_m;
    glm::quat& root = a.local_rotations[static_cast<size_t>(f) * joints];
    root = glm::normalize(yaw * root);
  }
}

TEST(AccuracyRegression, TurnsAndWalksAcross) {
  // A turning walker end to end: the walk turns over 15 frames from its first step and crosses the image.
  SynthOptions synth = SmallClip(75);
  synth.width_px = 960;
  synth.seed = 5;
  const int walk_from = synth.hold_frames + synth.blend_frames;
  // Measured (sixteenth session): 2D mean 1.49 %, p95 3.78 %, PA-MPJPE 86.7 mm (first frame 1.93 %, MPJPE
  // 144.2 mm); with every z = 0, 121.5 mm (MPJPE 179.2). Until then the PNG sequence was read at OpenCV's
  // 1 fps, so the direction-of-travel rule saw a crawl and left the turn flat: PA-MPJPE 120.5 mm, within 1 %
  // of z = 0. Now depth buys 29 %, and must buy 20 %. The side-on rules barely touch it: its costume is
  // textured, and LK keeps the neck, shoulders and knees that walk-across's plain clothes lose (without the
  // knee rule the same 2D; without both, PA-MPJPE 120.3 mm at 1 fps). So this bounds the whole path, not
  // those rules (the tracker's unit tests do).
  ExpectWithin(synth, {.err2d_mean_pct = 1.8, .err2d_p95_pct = 4.55, .pa_mpjpe_mm = 104, .pa_mpjpe_share_of_flat = 0.8},
               [&](Take* take) { TurnTake(walk_from, 15, 90, take); });
}

}  // namespace
}  // namespace vid2rig
