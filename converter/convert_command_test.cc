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

// The exit code of `vid2rig convert ARGS` parsed by CLI11 as main() does (-2: CLI11 refused the line).
int ConvertExitCode(const std::string& args) {
  CLI::App app;
  int exit_code = -1;
  AddConvertCommand(app, &exit_code);
  try {
    app.parse("convert " + args);
  } catch (const CLI::ParseError&) {
    return -2;
  }
  return exit_code;
}

// --smooth-cutoff is a command-line option, checked like the others (deleting it makes CLI11 refuse the
// line: -2, not the usage code 2 of a value that Check() refuses).
// The input is a video that does not exist: a line that passes every check fails on reading it (3).
TEST(Convert, SmoothCutoffIsACommandLineOption) {
  testing::ScratchFolder folder;
  const std::string output = (folder / "out.bvh").string();
  const std::string args = (folder / "missing.mp4").string() + " -o " + output + " ";
  EXPECT_EQ(ConvertExitCode(args + "--smooth-cutoff 3"), 3);
  EXPECT_EQ(ConvertExitCode(args + "--smooth-cutoff 0.01"), 2);
  EXPECT_EQ(ConvertExitCode(args + "--smooth oneeuro --smooth-cutoff 3"), 2);
  EXPECT_EQ(ConvertExitCode(args + "--no-such-option"), -2);
  EXPECT_EQ(ConvertExitCode(MakeInput(folder).string() + " -o " + output + " --smooth-cutoff 3"), 2);  // mocap
  EXPECT_FALSE(std::filesystem::exists(output));
}

// An option only the other kind of input reads is refused, not silently ignored; so are an explicit
// --fps 0 or --input-scale 0 (0 is "not given"), and a joints file not named .json.
TEST(Convert, OptionsTheInputDoesNotReadAreRefused) {
  ConvertOptions options;
  options.outputs = {"out.bvh"};
  options.metres_per_unit = 0.01;  // a typed --input-scale needs a value
  const auto refused = [&](const std::string& input, const std::string& option) {
    options.input = input;
    options.given = {option};
    const Status status = options.Check();
    return !status && status.error().kind == ErrorKind::kUsage &&
           status.error().message.find(option + " is read only for") != std::string::npos;
  };
  for (const char* video_only : {"--facing", "--background", "--max-frames", "--max-size", "--live", "--smooth",
                                 "--smooth-cutoff"}) {
    EXPECT_TRUE(refused("walk.bvh", video_only)) << video_only;
    EXPECT_FALSE(refused("walk.mp4", video_only)) << video_only;
  }
  for (const char* mocap_only : {"--input-scale", "--keep-up-axis", "--body-model"}) {
    EXPECT_TRUE(refused("walk.mp4", mocap_only)) << mocap_only;
    EXPECT_TRUE(refused("frames/%04d.png", mocap_only)) << mocap_only;
    EXPECT_FALSE(refused("walk.bvh", mocap_only)) << mocap_only;
  }
  EXPECT_FALSE(refused("rig.glb", "--input-scale"));  // glTF has metres, but a file may not say so
  EXPECT_TRUE(refused("rig.glb", "--keep-up-axis"));   // only BVH has no fixed up axis
  EXPECT_FALSE(refused("rig.fbx", "--input-scale"));   // overrides the file's UnitScaleFactor
  EXPECT_FALSE(refused("rig.fbx", "--body-model"));    // a Mixamo download
  EXPECT_FALSE(refused("rig.fbx", "--subject-height"));
  EXPECT_TRUE(refused("rig.fbx", "--keep-up-axis"));   // FBX says its own axes
  EXPECT_TRUE(refused("rig.fbx", "--facing"));         // an FBX is mocap, not video
  EXPECT_TRUE(refused("take.json", "--input-scale"));
  EXPECT_TRUE(refused("take.json", "--body-model"));  // already the body model
  // The height scales a video and is recorded in a rig's joints file; a joints file has its own.
  EXPECT_FALSE(refused("walk.bvh", "--subject-height"));
  EXPECT_FALSE(refused("camera:0", "--subject-height"));
  EXPECT_TRUE(refused("take.json", "--subject-height"));
  options.input = "walk.bvh";
  options.given = {"--subject-height", "--body-model"};
  options.to_body_model = true;  // which measures the rig's height
  EXPECT_FALSE(options.Check());
  options.to_body_model = false;
  options.max_frames = 1;  // an option that does not apply is named as such, not range-checked
  EXPECT_TRUE(refused("walk.bvh", "--max-frames"));
  options.max_frames = 1'000'000;
  // The command line fills `given`: refused before the (missing) input is read, which would be code 3.
  EXPECT_EQ(ConvertExitCode("missing.bvh -o out.bvh --background plate.png"), 2);
  EXPECT_EQ(ConvertExitCode("missing.mp4 -o out.bvh --keep-up-axis"), 2);
  EXPECT_EQ(ConvertExitCode("missing.bvh -o out.bvh"), 3);
  // A folder that takes no new files is an output error found before the input is read (which would be 3).
  EXPECT_EQ(ConvertExitCode("missing.mp4 -o /proc/out.bvh"), 5);

  options.input = "walk.bvh";
  options.given = {"--fps"};
  options.fps = 0;
  EXPECT_FALSE(options.Check());
  options.fps = 0.001;
  EXPECT_FALSE(options.Check());
  options.fps = 24;
  EXPECT_TRUE(options.Check());
  options.given = {"--input-scale"};
  options.fps = 0;
  options.metres_per_unit = 0;
  EXPECT_FALSE(options.Check());
  options.metres_per_unit = 0.01;
  EXPECT_TRUE(options.Check());
  options.metres_per_unit = 1e300;  // would overflow the rig's offsets: said here, not by a writer later
  EXPECT_NE(options.Check().error().message.find("--input-scale 1e+300 must be positive and at most 1000"),
            std::string::npos) << options.Check().error().message;
  options.metres_per_unit = 0.01;
  options.given.clear();
  options.joints_path = "joints.bvh";
  EXPECT_FALSE(options.Check());
  options.joints_path = "joints.JSON";
  EXPECT_TRUE(options.Check());
}

TEST(Convert, OutputOptionsNeedAnOutputThatReadsThem) {
  ConvertOptions options;
  options.input = "walk.bvh";
  const auto check = [&](std::vector<std::string> outputs, const std::string& option) {
    options.outputs = std::move(outputs);
    options.given = {option};
    return options.Check();
  };
  const auto refused = [&](std::vector<std::string> outputs, const std::string& option) {
    const Status status = check(std::move(outputs), option);
    return !status && status.error().kind == ErrorKind::kUsage &&
           status.error().message.find(option + " is read only for") != std::string::npos;
  };
  // Only a mesh-carrying output reads --no-mesh; only FBX runs Blender.
  EXPECT_TRUE(refused({"out.bvh"}, "--no-mesh"));
  EXPECT_TRUE(refused({"out.bvh", "out.json"}, "--no-mesh"));
  EXPECT_TRUE(check({"out.bvh", "out.glb"}, "--no-mesh"));
  EXPECT_TRUE(check({"out.gltf"}, "--no-mesh"));
  EXPECT_TRUE(check({"out.fbx"}, "--no-mesh"));
  EXPECT_TRUE(refused({"out.glb"}, "--blender"));
  EXPECT_TRUE(check({"out.glb", "out.fbx"}, "--blender"));
  // An unknown output format is the mistake to name (RunConvert does), not the option.
  EXPECT_TRUE(check({"out.xyz"}, "--no-mesh"));
  options.joints_path = "take.json";  // --joints is not a mesh output either
  EXPECT_TRUE(refused({}, "--no-mesh"));
  // The command line fills `given`, and nothing is read: usage, not the missing input's code 3.
  EXPECT_EQ(ConvertExitCode("missing.bvh -o out.bvh --no-mesh"), 2);
  EXPECT_EQ(ConvertExitCode("missing.bvh -o out.glb --blender /usr/bin/blender"), 2);
  EXPECT_EQ(ConvertExitCode("missing.bvh -o out.glb --no-mesh"), 3);
}

// Mocap is read from disk; only video comes from a URL (a .bvh URL used to get "no such file").
TEST(Convert, AMocapFileIsNotReadFromAURL) {
  ConvertOptions options;
  options.outputs = {"out.glb"};
  options.input = "https://example.org/walk.bvh";
  const Status url = options.Check();
  ASSERT_FALSE(url);
  EXPECT_EQ(url.error().kind, ErrorKind::kUsage);
  EXPECT_NE(url.error().message.find("download it first"), std::string::npos) << url.error().message;
  options.input = "rtsp://example.org/walk";
  EXPECT_TRUE(options.Check());
}

// Each -o takes one file: `-o out.glb takes/*.bvh` once made every take after the first an output,
// overwritten with the conversion of the last. Now CLI11 refuses the extra words and nothing is written.
TEST(Convert, EachOutputOptionTakesOneFile) {
  testing::ScratchFolder folder;
  const std::string first = MakeInput(folder).string();
  const auto second = folder / "second.bvh";  // another take: an overwrite would change its bytes
  ASSERT_TRUE(ExportFile(*FindExporter("bvh"), testing::SmoothRandomBodyTake(7, 0.3, 3), {}, second));
  const std::string first_before = testing::ReadText(first), second_before = testing::ReadText(second);
  EXPECT_EQ(ConvertExitCode("-o " + (folder / "out.glb").string() + " " + first + " " + second.string()), -2);
  EXPECT_EQ(testing::ReadText(first), first_before);
  EXPECT_EQ(testing::ReadText(second), second_before);
  EXPECT_FALSE(std::filesystem::exists(folder / "out.glb"));
  EXPECT_EQ(ConvertExitCode(first + " -o " + (folder / "a.bvh").string() + " -o " + (folder / "a.glb").string()), 0);
  EXPECT_TRUE(std::filesystem::exists(folder / "a.bvh"));
  EXPECT_TRUE(std::filesystem::exists(folder / "a.glb"));
}

// One run's outputs are all written or none: an FBX export that fails (Blender exits 1) leaves the older
// .glb of the same run's name as it was, and no temporary behind.
TEST(Convert, AFailedOutputKeepsEveryOlderFile) {
  testing::ScratchFolder folder;
  ConvertOptions options;
  options.input = MakeInput(folder);
  testing::WriteText(folder / "take.glb", "older take");
  options.outputs = {(folder / "take.glb").string(), (folder / "take.fbx").string()};
  options.blender_path = "/bin/false";
  const Status status = RunConvert(options);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kOutput);
  EXPECT_NE(status.error().message.find("take.fbx"), std::string::npos) << status.error().message;
  EXPECT_EQ(testing::ReadText(folder / "take.glb"), "older take");
  EXPECT_FALSE(std::filesystem::exists(folder / "take.fbx"));
  EXPECT_EQ(testing::FileCount(folder.path()), 2);  // in.bvh and take.glb
}

// The bundled sample's first `frames` frames as PNGs in `folder`, %04d.png (false if the sample is absent),
// and the options that convert them as the README does.
bool WriteSampleFrames(const testing::ScratchFolder& folder, int frames) {
  cv::VideoCapture video((std::filesystem::path(VID2RIG_SOURCE_DIR) / "samples" / "walk.mp4").string());
  cv::Mat frame;
  for (int f = 0; f < frames && video.read(frame); ++f) cv::imwrite(fmt::format("{}/{:04d}.png", folder.path().string(), f), frame);
  return std::filesystem::exists(folder / fmt::format("{:04d}.png", frames - 1));
}
ConvertOptions SampleFramesOptions(const testing::ScratchFolder& folder) {
  ConvertOptions options;
  options.input = (folder / "%04d.png").string();
  options.background_path = (std::filesystem::path(VID2RIG_SOURCE_DIR) / "samples" / "walk.background.png").string();
  return options;
}

// A plate that is not there is said as such, before the clip is sampled for the background (which is a
// pass through it); it used to be "cannot read the background plate" after that pass.
TEST(Convert, AMissingPlateIsNamedAsMissing) {
  testing::ScratchFolder folder;
  if (!WriteSampleFrames(folder, 3)) GTEST_SKIP() << "samples/walk.mp4 absent";
  ConvertOptions options = SampleFramesOptions(folder);
  options.background_path = (folder / "plate.png").string();
  options.outputs = {(folder / "out.bvh").string()};
  const Status status = RunConvert(options);
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kInput);
  EXPECT_EQ(status.error().message, options.background_path + ": no such file");
  EXPECT_FALSE(std::filesystem::exists(folder / "out.bvh"));
}

// --smooth-cutoff reaches the filter: the bundled sample's first 30 frames converted at 2 Hz move more
// smoothly than at the default 6 Hz (mean joint acceleration in the written BVH; the same cutoff both times
// would give a ratio of 1).
TEST(Convert, SmoothCutoffReachesTheFilter) {
  testing::ScratchFolder folder;
  if (!WriteSampleFrames(folder, 30)) GTEST_SKIP() << "samples/walk.mp4 absent";
  const auto mean_acceleration_m = [&](std::optional<double> cutoff_hz, const std::string& name) {
    ConvertOptions options = SampleFramesOptions(folder);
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
