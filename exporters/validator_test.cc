#include "exporters/validator.h"

#include <gtest/gtest.h>

#include "exporters/registry.h"
#include "exporters/test_files.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

TEST(Validator, DispatchesByExtension) {
  testing::ScratchFolder folder;
  const Take take = testing::SmoothRandomBodyTake(5, 0.5, 2);
  for (const char* name : {"t.bvh", "t.glb", "t.gltf", "t.json"}) {
    const auto path = folder / name;
    ASSERT_TRUE(ExportFile(*FindExporterByExtension(path.extension().string()), take, {}, path));
    const auto defects = ValidateFile(path);
    ASSERT_TRUE(defects) << name;
    EXPECT_TRUE(defects->empty()) << name << ": " << (defects->empty() ? "" : defects->front());
  }
  testing::WriteText(folder / "x.txt", "hello");
  EXPECT_EQ(ValidateFile(folder / "x.txt").error().kind, ErrorKind::kUsage);
  EXPECT_EQ(ValidateFile(folder / "missing.bvh").error().kind, ErrorKind::kInput);
}

TEST(Validator, TruncatedFilesHaveDefects) {
  testing::ScratchFolder folder;
  const Take take = testing::SmoothRandomBodyTake(5, 0.5, 2);
  for (const char* name : {"t.bvh", "t.glb", "t.json"}) {
    const auto path = folder / name;
    ASSERT_TRUE(ExportFile(*FindExporterByExtension(path.extension().string()), take, {}, path));
    const std::string text = testing::ReadText(path);
    testing::WriteText(path, text.substr(0, text.size() * 2 / 3));
    const auto defects = ValidateFile(path);
    ASSERT_TRUE(defects);
    EXPECT_FALSE(defects->empty()) << name;
  }
}

}  // namespace
}  // namespace vid2rig
