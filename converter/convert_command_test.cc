#include "converter/convert_command.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "exporters/registry.h"
#include "exporters/test_files.h"
#include "skeleton/body_model.h"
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
  for (const double bad_hz : {0.0, -1.0, std::nan(""), 1e4}) {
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
