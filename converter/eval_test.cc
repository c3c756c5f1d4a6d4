#include "converter/eval.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "exporters/bvh.h"
#include "exporters/joints_json.h"
#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

using namespace body;
namespace fs = std::filesystem;

// Truth of a synthetic clip, from the synth stage's take and camera (no pixels needed here).
SynthTruth MakeTruth(int mocap_frames, unsigned seed = 3) {
  SynthOptions options;
  options.hold_frames = 8;
  options.blend_frames = 10;
  const Take take = MakeSynthTake(testing::SmoothRandomBodyTake(mocap_frames, 0.35, seed), options).value();
  const SynthCamera camera = MakeSynthCamera(options);
  SynthTruth truth = MakeSynthTruthHeader(options, camera);
  const std::vector<glm::vec3> positions = AllJointPositions(take.skeleton, take.animation);
  for (int f = 0; f < take.animation.frame_count; ++f) {
    Pose3D world;
    JointsInImage image;
    for (int j = 0; j < kJointCount; ++j) {
      world[j] = positions[f * kJointCount + j];
      image[j] = camera.Project(glm::dvec3(world[j]));
    }
    truth.joints_in_world_m.push_back(world);
    truth.joints_in_image_px.push_back(image);
  }
  return truth;
}

EvalResult Identical(const SynthTruth& truth) {
  EvalResult result;
  result.joints_in_world_m = truth.joints_in_world_m;
  result.joints_in_image_px = truth.joints_in_image_px;
  result.fps = 30;
  return result;
}

TEST(Eval, IdenticalResultScoresZero) {
  const SynthTruth truth = MakeTruth(40);
  const EvalReport report = Evaluate(truth, Identical(truth)).value();
  EXPECT_EQ(report.frames_truth, 58);
  EXPECT_EQ(report.frames_result, 58);
  EXPECT_NEAR(report.mpjpe_mm, 0, 1e-9);
  EXPECT_NEAR(report.pa_mpjpe_mm, 0, 1e-3);
  EXPECT_NEAR(report.err2d_mean_pct, 0, 1e-12);
  EXPECT_NEAR(report.err2d_max_pct, 0, 1e-12);
  EXPECT_EQ(report.pck2, 1.0);
  // Truth bones are rigid (the synth take is a rotation animation).
  EXPECT_LT(report.bone_length_std_mm_max, 0.01);
}

TEST(Eval, A3DShiftVanishesAfterHipCentring) {
  const SynthTruth truth = MakeTruth(20);
  EvalResult result = Identical(truth);
  double root_z_max = 0;
  for (Pose3D& pose : result.joints_in_world_m) {
    for (glm::vec3& p : pose) p += glm::vec3(0.01f, -0.01f, 0.01f);
    root_z_max = std::max(root_z_max, std::abs(double(pose[kAbdomen].z)));
  }
  const EvalReport report = Evaluate(truth, result).value();
  EXPECT_NEAR(report.mpjpe_mm, 0, 1e-3);
  EXPECT_NEAR(report.pa_mpjpe_mm, 0, 1e-3);
  EXPECT_NEAR(report.root_abs_z_max_m, root_z_max, 1e-7);
  EXPECT_GT(report.root_abs_z_max_m, 0.0099);
}

TEST(Eval, A3DErrorOnOneJointIsItsMeanOverTrackedJoints) {
  const SynthTruth truth = MakeTruth(20);
  EvalResult result = Identical(truth);
  for (Pose3D& pose : result.joints_in_world_m) pose[kLeftWrist].z += 0.07f;
  const EvalReport report = Evaluate(truth, result).value();
  EXPECT_NEAR(report.mpjpe_mm, 70.0 / 14, 1e-3);
  EXPECT_NEAR(report.mpjpe_mm_per_joint[4], 70.0, 1e-3);  // kTrackedJoints[4] = left wrist
  EXPECT_NEAR(report.mpjpe_mm_per_joint[0], 0.0, 1e-3);
}

// The flat baseline keeps x, y and the 2D, and sets every depth to 0; the truth's depth is what it loses.
TEST(Eval, FlatDepthZeroesOnlyTheDepth) {
  const SynthTruth truth = MakeTruth(20);
  const EvalResult exact = Identical(truth);
  const EvalResult flat = WithFlatDepth(exact);
  ASSERT_EQ(flat.joints_in_world_m.size(), exact.joints_in_world_m.size());
  double truth_depth_m = 0;
  for (size_t f = 0; f < flat.joints_in_world_m.size(); ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      const glm::vec3& e = exact.joints_in_world_m[f][j];
      EXPECT_EQ(flat.joints_in_world_m[f][j], glm::vec3(e.x, e.y, 0));
      truth_depth_m = std::max(truth_depth_m, static_cast<double>(std::abs(e.z - exact.joints_in_world_m[f][kAbdomen].z)));
    }
  }
  EXPECT_EQ(flat.joints_in_image_px, exact.joints_in_image_px);
  ASSERT_GT(truth_depth_m, 0.05);  // the take has depth to lose
  const EvalReport report = Evaluate(truth, flat).value();
  EXPECT_GT(report.mpjpe_mm, 1);
  EXPECT_NEAR(report.err2d_mean_pct, 0, 1e-12);
}

TEST(Eval, A2DOffsetOfOnePercentIsOnePercent) {
  const SynthTruth truth = MakeTruth(20);
  EvalResult result = Identical(truth);
  const double offset_px = 0.01 * 640;  // max(640, 480)
  for (JointsInImage& image : result.joints_in_image_px) {
    for (cv::Point2d& p : image) p += cv::Point2d(0.6, 0.8) * offset_px;
  }
  EvalReport report = Evaluate(truth, result).value();
  EXPECT_NEAR(report.err2d_mean_pct, 1.0, 1e-9);
  EXPECT_NEAR(report.err2d_p95_pct, 1.0, 1e-9);
  EXPECT_NEAR(report.err2d_max_pct_every50, 1.0, 1e-9);
  EXPECT_NEAR(report.err2d_first_frame_max_pct, 1.0, 1e-9);
  EXPECT_EQ(report.pck2, 1.0);
  for (JointsInImage& image : result.joints_in_image_px) image[kHead] += cv::Point2d(2 * offset_px, 0);
  report = Evaluate(truth, result).value();
  EXPECT_NEAR(report.pck2, 13.0 / 14, 1e-12);  // the head is now beyond 2 %
}

TEST(Eval, TheEvery50ProtocolSamplesFrames0And50) {
  const SynthTruth truth = MakeTruth(60);  // 78 frames
  EvalResult result = Identical(truth);
  result.joints_in_image_px[25][kLeftKnee].x += 64;  // 10 %, between the samples
  EvalReport report = Evaluate(truth, result).value();
  EXPECT_NEAR(report.err2d_max_pct, 10, 1e-9);
  EXPECT_NEAR(report.err2d_max_pct_every50, 0, 1e-12);
  result.joints_in_image_px[50][kLeftKnee].x += 32;  // 5 %, on a sample
  report = Evaluate(truth, result).value();
  EXPECT_NEAR(report.err2d_max_pct_every50, 5, 1e-9);
  EXPECT_NEAR(report.err2d_max_pct_per_joint_every50[9], 5, 1e-9);  // kTrackedJoints[9] = left knee
}

TEST(Eval, ProcrustesUndoesRotationScaleAndTranslation) {
  const SynthTruth truth = MakeTruth(20);
  EvalResult result = Identical(truth);
  const glm::dquat rotation = glm::angleAxis(0.7, glm::normalize(glm::dvec3(1, 2, 3)));
  for (Pose3D& pose : result.joints_in_world_m) {
    for (glm::vec3& p : pose) p = glm::vec3(1.3 * (rotation * glm::dvec3(p)) + glm::dvec3(0.5, -0.2, 2));
  }
  const EvalReport report = Evaluate(truth, result).value();
  EXPECT_GT(report.mpjpe_mm, 100);
  EXPECT_NEAR(report.pa_mpjpe_mm, 0, 1e-3);

  // Directly: the aligned points are the targets.
  std::vector<glm::dvec3> y = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 3}, {1, 1, 1}};
  std::vector<glm::dvec3> x;
  for (const glm::dvec3& p : y) x.push_back(0.5 * (glm::conjugate(rotation) * p) - glm::dvec3(4, 5, 6));
  const std::vector<glm::dvec3> aligned = ProcrustesAligned(x, y);
  for (size_t i = 0; i < y.size(); ++i) EXPECT_NEAR(glm::length(aligned[i] - y[i]), 0, 1e-9);
  // A mirror image is not undone (rotation only, as in score.py).
  for (glm::dvec3& p : x) p.x = -p.x;
  const std::vector<glm::dvec3> mirrored = ProcrustesAligned(x, y);
  double error = 0;
  for (size_t i = 0; i < y.size(); ++i) error += glm::length(mirrored[i] - y[i]);
  EXPECT_GT(error, 0.5);
}

TEST(Eval, BoneLengthStdMeasuresAStretchingBone) {
  const SynthTruth truth = MakeTruth(20);
  EvalResult result = Identical(truth);
  for (size_t f = 0; f < result.joints_in_world_m.size(); ++f) {
    Pose3D& pose = result.joints_in_world_m[f];
    const glm::vec3 shank = glm::normalize(pose[kLeftAnkle] - pose[kLeftKnee]);
    pose[kLeftAnkle] += (f % 2 ? 0.01f : -0.01f) * shank;  // +-1 cm: population std 10 mm
  }
  const EvalReport report = Evaluate(truth, result).value();
  EXPECT_NEAR(report.bone_length_std_mm[kLeftAnkle], 10.0, 0.01);
  EXPECT_NEAR(report.bone_length_std_mm_max, 10.0, 0.01);
  EXPECT_LT(report.bone_length_std_mm[kLeftKnee], 0.01);
}

TEST(Eval, ReadsBvhAndJointsResults) {
  Take take = testing::SmoothRandomBodyTake(5, 0.3, 9);
  std::stringstream bvh;
  ASSERT_TRUE(WriteBvh(take, ExportOptions{}, bvh).has_value());
  const EvalResult from_bvh = ReadBvhResult(bvh).value();
  ASSERT_EQ(from_bvh.joints_in_world_m.size(), 5u);
  EXPECT_NEAR(from_bvh.fps, 30, 1e-6);
  const std::vector<glm::vec3> positions = AllJointPositions(take.skeleton, take.animation);
  for (int f = 0; f < 5; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      EXPECT_NEAR(glm::length(from_bvh.joints_in_world_m[f][j] - positions[f * kJointCount + j]), 0, 1e-5);
    }
  }
  ImageTrack image;
  image.width_px = 640, image.height_px = 480;
  for (int k = 0; k < 5 * kJointCount; ++k) image.joints_in_image_px.emplace_back(k, 2 * k), image.confidence.push_back(1);
  take.image = image;
  std::stringstream joints;
  ASSERT_TRUE(WriteJointsJson(take, ExportOptions{}, joints).has_value());
  const EvalResult from_joints = ReadJointsResult(joints).value();
  ASSERT_EQ(from_joints.joints_in_image_px.size(), 5u);
  EXPECT_EQ(from_joints.joints_in_image_px[1][3], cv::Point2d(19, 38));
  EXPECT_NEAR(glm::length(from_joints.joints_in_world_m[4][6] - positions[4 * kJointCount + 6]), 0, 1e-4);
  std::stringstream not_bvh("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}\n"
                            "MOTION\nFrames: 1\nFrame Time: 0.033\n0 0 0\n");
  const Expected<EvalResult> missing = ReadBvhResult(not_bvh);
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("Abdomen"), std::string::npos);
}

// --- Against the shared tools/score.py --------------------------------------------------------------

std::string RunCommand(const std::string& command, int* status) {
  std::string output;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return output;
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) output.append(buffer, n);
  *status = pclose(pipe);
  return output;
}

TEST(Eval, AgreesWithScorePy) {
  const fs::path score = fs::path(VID2RIG_SHARED_DIR) / "tools" / "score.py";
  if (!fs::exists(score)) GTEST_SKIP() << "../shared absent: " << score;
  const std::string python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  int status = -1;
  RunCommand(python + " -c 'import numpy' 2>/dev/null", &status);
  if (status != 0) GTEST_SKIP() << python << " has no numpy, so score.py cannot run";

  // A rendered clip (the truth is what the renderer reports), and a result made from its truth with
  // errors: world and image joints jittered, then through the joints file's solver to a rigid BVH.
  SynthOptions options;
  options.width_px = 320, options.height_px = 240;
  const Take take = MakeSynthTake(testing::SmoothRandomBodyTake(90, 0.35, 21), options).value();
  const SynthRenderer renderer(options, MakeRoomBackground(options));
  SynthTruth truth = MakeSynthTruthHeader(options, renderer.camera());
  ASSERT_TRUE(RenderSynthTake(take, renderer, [&](const SynthFrame& frame) -> Status {
    truth.joints_in_image_px.push_back(frame.joints_in_image_px);
    truth.joints_in_world_m.push_back(frame.joints_in_world_m);
    return {};
  }).has_value());
  ASSERT_EQ(truth.joints_in_world_m.size(), 8u + 10u + 90u);

  std::mt19937 rng(5);
  std::normal_distribution<double> jitter_m(0, 0.015), jitter_px(0, 4);
  nlohmann::json joints_doc = {{"format", "vid2rig-joints"}, {"version", 1}, {"fps", 30}, {"width", 320},
                               {"height", 240}, {"subject_height_m", 1.75}};
  joints_doc["joints"] = nlohmann::json::array();
  for (std::string_view name : kFileNames) joints_doc["joints"].push_back(std::string(name));
  joints_doc["frames"] = nlohmann::json::array();
  for (size_t f = 0; f < truth.joints_in_world_m.size(); ++f) {
    nlohmann::json world = nlohmann::json::array(), image = nlohmann::json::array();
    for (int j = 0; j < kJointCount; ++j) {
      const glm::vec3& w = truth.joints_in_world_m[f][j];
      const cv::Point2d& p = truth.joints_in_image_px[f][j];
      world.push_back({w.x + jitter_m(rng), w.y + jitter_m(rng), w.z + jitter_m(rng)});
      image.push_back({p.x + jitter_px(rng), p.y + jitter_px(rng)});
    }
    joints_doc["frames"].push_back({{"world", world}, {"image", image}});
  }
  std::stringstream joints_in(joints_doc.dump());
  const Take result = ReadJointsJson(joints_in, ImportOptions{}).value();

  const fs::path dir = fs::temp_directory_path() / ("vid2rig_eval_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path truth_path = dir / "clip.truth.json", bvh_path = dir / "result.bvh", joints_path = dir / "result.json";
  {
    std::ofstream t(truth_path), b(bvh_path), j(joints_path);
    ASSERT_TRUE(WriteSynthTruth(truth, t).has_value());
    ASSERT_TRUE(WriteBvh(result, ExportOptions{}, b).has_value());
    ASSERT_TRUE(WriteJointsJson(result, ExportOptions{}, j).has_value());
  }
  const std::string output = RunCommand(
      python + " " + score.string() + " " + truth_path.string() + " " + bvh_path.string() + " " + joints_path.string(),
      &status);
  ASSERT_EQ(status, 0) << output;
  const nlohmann::json theirs = nlohmann::json::parse(output);

  // Ours, through the same files.
  std::ifstream t(truth_path), b(bvh_path), j(joints_path);
  EvalResult ours_result = ReadJointsResult(j).value();
  ours_result.joints_in_world_m = ReadBvhResult(b).value().joints_in_world_m;
  const EvalReport report = Evaluate(ReadSynthTruth(t).value(), ours_result).value();
  const nlohmann::json ours = nlohmann::json::parse(EvalReportJson(report));
  fs::remove_all(dir);

  EXPECT_EQ(ours["frames_truth"], theirs["frames_truth"]);
  EXPECT_EQ(ours["frames_bvh"], theirs["frames_bvh"]);
  EXPECT_GT(theirs["mpjpe_mm"].get<double>(), 5.0) << "the result should carry real errors";
  for (const char* key : {"mpjpe_mm", "pa_mpjpe_mm"}) {
    EXPECT_NEAR(ours[key].get<double>(), theirs[key].get<double>(), 0.1 + 1e-9) << key;
  }
  for (const char* key : {"err2d_mean_pct", "err2d_p95_pct", "err2d_max_pct_every50", "err2d_first_frame_max_pct"}) {
    EXPECT_NEAR(ours[key].get<double>(), theirs[key].get<double>(), 0.01 + 1e-9) << key;
  }
  EXPECT_NEAR(ours["pck2pct"].get<double>(), theirs["pck2pct"].get<double>(), 0.001 + 1e-9);
  EXPECT_NEAR(ours["root_abs_z_max_m"].get<double>(), theirs["root_abs_z_max_m"].get<double>(), 1e-5);
  for (auto& [joint, value] : theirs["mpjpe_mm_per_joint"].items()) {
    EXPECT_NEAR(ours["mpjpe_mm_per_joint"][joint].get<double>(), value.get<double>(), 0.1 + 1e-9) << joint;
  }
  for (auto& [joint, value] : theirs["err2d_max_pct_per_joint_every50"].items()) {
    EXPECT_NEAR(ours["err2d_max_pct_per_joint_every50"][joint].get<double>(), value.get<double>(), 0.01 + 1e-9) << joint;
  }
}

}  // namespace
}  // namespace vid2rig
