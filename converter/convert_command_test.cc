#include "converter/convert_command.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "converter/commands.h"
#include "exporters/registry.h"
#include "exporters/test_files.h"
#include "skeleton/body_model.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

// A mocap file to convert, written with our own BVH exporter.
std::filesystem::path MakeInput(const testing::ScratchFolder& folder) {
  const auto path = folder / "in.bvh";
  EXPECT_TRUE(ExportFile(*FindExporter("bvh"), testing::SmoothRandomBodyTake(12, 0.6, 8), {}, path));
  return path;
}

TEST(Convert, WritesEveryOutput) {
  testing::ScratchFolder folder;
  ConvertOptions options;
  options.input = MakeInput(folder);
  options.outputs = {(folder / "a.bvh").string(), (folder / "a.glb").string(), (folder / "a.gltf").string()};
  options.joints_path = (folder / "a.json").string();
  ASSERT_TRUE(RunConvert(options));
  for (const char* name : {"a.bvh", "a.glb", "a.gltf", "a.json"}) {
    EXPECT_GT(std::filesystem::file_size(folder / name), 100u) << name;
  }
  const auto back = ImportFile(folder / "a.glb", {});
  ASSERT_TRUE(back);
  EXPECT_EQ(back->animation.frame_count, 12);
}

TEST(Convert, UnknownFormatIsAUsageErrorAndWritesNothing) {
  testing::ScratchFolder folder;
  ConvertOptions options;
  options.input = MakeInput(folder);
  options.outputs = {(folder / "a.bvh").string(), (folder / "a.xyz").string()};
  const Status status = RunConvert(options);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kUsage);
  EXPECT_NE(status.error().message.find(".xyz"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(folder / "a.bvh"));  // refused before any work
}

TEST(Convert, BadInputsAreRefusedWithTheirKind) {
  testing::ScratchFolder folder;
  ConvertOptions options;
  options.outputs = {(folder / "a.bvh").string()};
  options.input = (folder / "missing.bvh").string();
  EXPECT_EQ(RunConvert(options).error().kind, ErrorKind::kInput);
  testing::WriteText(folder / "garbage.bvh", "HIERARCHY\nROOT x\n{\n OFFSET 0 0\n");
  options.input = (folder / "garbage.bvh").string();
  EXPECT_EQ(RunConvert(options).error().kind, ErrorKind::kInput);
  EXPECT_FALSE(std::filesystem::exists(folder / "a.bvh"));
  options.input = MakeInput(folder);
  options.outputs = {(folder / "nowhere/a.bvh").string()};
  EXPECT_EQ(RunConvert(options).error().kind, ErrorKind::kOutput);
  options.outputs = {options.input};
  EXPECT_EQ(RunConvert(options).error().kind, ErrorKind::kUsage);  // would overwrite its own input
}

TEST(Convert, OptionsCheck) {
  ConvertOptions options;
  EXPECT_FALSE(options.Check());  // no input
  options.input = "x.bvh";
  EXPECT_FALSE(options.Check());  // no output
  options.outputs = {"y.bvh"};
  EXPECT_TRUE(options.Check());
  options.subject_height_m = 17.5;
  EXPECT_FALSE(options.Check());
  options.subject_height_m = 1.75;
  options.facing = "sideways";
  EXPECT_FALSE(options.Check());
  options.facing = "auto";
  options.smooth_cutoff_hz = 8;
  EXPECT_TRUE(options.Check());
  for (const double good_hz : {0.1, 400.0}) {
    options.smooth_cutoff_hz = good_hz;
    EXPECT_TRUE(options.Check()) << good_hz;
  }
  for (const double bad_hz : {0.0, -1.0, 1e-9, 0.05, 401.0, std::nan(""), double{INFINITY}}) {
    options.smooth_cutoff_hz = bad_hz;
    EXPECT_FALSE(options.Check()) << bad_hz;
  }
  options.smooth_cutoff_hz = 8;
  options.smoothing = "oneeuro";  // the cutoff is the Butterworth filter's
  const Status status = options.Check();
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kUsage);
  EXPECT_NE(status.error().message.find("--smooth butterworth"), std::string::npos) << status.error().message;
}

// --smooth-cutoff is a command-line option, checked like the others.
TEST(Convert, SmoothCutoffIsACommandLineOption) {
  testing::ScratchFolder folder;
  const std::string input = MakeInput(folder).string(), output = (folder / "out.bvh").string();
  const auto exit_code_of = [&](const std::string& extra) {
    CLI::App app;
    int exit_code = -1;
    AddConvertCommand(app, &exit_code);
    try {
      app.parse("convert " + input + " -o " + output + " " + extra);
    } catch (const CLI::ParseError&) {
      return -2;
    }
    return exit_code;
  };
  EXPECT_EQ(exit_code_of("--smooth-cutoff 3"), 0);  // checked, then unused: the input is mocap
  EXPECT_EQ(exit_code_of("--smooth-cutoff 0.01"), 2);
  EXPECT_EQ(exit_code_of("--smooth oneeuro --smooth-cutoff 3"), 2);
  EXPECT_EQ(exit_code_of("--smooth oneeuro"), 0);
}

// --smooth-cutoff reaches the filter: the bundled sample's first 30 frames converted at 2 Hz move more
// smoothly than at the default 6 Hz (mean joint acceleration in the written BVH; the same cutoff both times
// would give a ratio of 1).
TEST(Convert, SmoothCutoffReachesTheFilter) {
  const std::filesystem::path samples = std::filesystem::path(VID2RIG_SOURCE_DIR) / "samples";
  if (!std::filesystem::exists(samples / "walk.mp4")) GTEST_SKIP() << "samples/walk.mp4 absent";
  testing::ScratchFolder folder;
  cv::VideoCapture video((samples / "walk.mp4").string());
  cv::Mat frame;
  for (int f = 0; f < 30 && video.read(frame); ++f) cv::imwrite(fmt::format("{}/{:04d}.png", folder.path().string(), f), frame);
  ASSERT_TRUE(std::filesystem::exists(folder / "0029.png"));
  const auto mean_acceleration_m = [&](std::optional<double> cutoff_hz, const std::string& name) {
    ConvertOptions options;
    options.input = (folder / "%04d.png").string();
    options.fps = 30;
    options.background_path = (samples / "walk.background.png").string();
    options.outputs = {(folder / name).string()};
    options.smooth_cutoff_hz = cutoff_hz;
    EXPECT_TRUE(RunConvert(options));
    const auto take = ImportFile(folder / name, {});
    EXPECT_TRUE(take);
    if (!take) return 0.0;
    const auto joints_in_world_m = AllJointPositions(take->skeleton, take->animation);
    const int joints = take->skeleton.JointCount(), frames = take->animation.frame_count;
    double sum = 0;
    for (int f = 1; f + 1 < frames; ++f) {
      for (int j = 0; j < joints; ++j) {
        const auto at = [&](int g) { return joints_in_world_m[static_cast<size_t>(g) * joints + j]; };
        sum += glm::length(at(f + 1) - 2.0f * at(f) + at(f - 1));
      }
    }
    return sum / ((frames - 2) * joints);
  };
  const double default_m = mean_acceleration_m(std::nullopt, "default.bvh");
  const double low_m = mean_acceleration_m(2.0, "low.bvh");
  std::printf("mean joint acceleration: default %.2f mm/frame^2, 2 Hz %.2f (ratio %.2f)\n", 1e3 * default_m,
              1e3 * low_m, low_m / default_m);
  ASSERT_GT(default_m, 0);
  EXPECT_LT(low_m, 0.8 * default_m);
}

TEST(Convert, BodyModelRetargetGivesTheContractSkeleton) {
  testing::ScratchFolder folder;
  ConvertOptions options;
  options.input = MakeInput(folder);
  options.outputs = {(folder / "body.bvh").string()};
  options.to_body_model = true;
  ASSERT_TRUE(RunConvert(options));
  const auto back = ImportFile(folder / "body.bvh", {});
  ASSERT_TRUE(back);
  EXPECT_TRUE(body::IsBodyModel(back->skeleton));
}

}  // namespace
}  // namespace vid2rig
