#include "exporters/validator.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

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
  EXPECT_NE(ValidateFile(folder / "x.txt").error().message.find("(.bvh, .glb, .gltf, .fbx, .json)"), std::string::npos);
  EXPECT_EQ(ValidateFile(folder / "missing.bvh").error().kind, ErrorKind::kInput);
}

// A .gltf whose buffer is a file beside it, validated from another working directory: the buffer
// resolves in the .gltf's folder, not the current one.
TEST(Validator, AGltfsExternalBufferResolvesBesideIt) {
  testing::ScratchFolder folder;
  const Take take = testing::SmoothRandomBodyTake(5, 0.5, 2);
  const auto embedded = folder / "embedded.gltf";
  ASSERT_TRUE(ExportFile(*FindExporter("gltf"), take, {}, embedded));
  const std::string text = testing::ReadText(embedded);
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string error, warning;
  ASSERT_TRUE(loader.LoadASCIIFromString(&model, &error, &warning, text.data(), text.size(), "")) << error;
  ASSERT_EQ(model.buffers.size(), 1u);
  std::filesystem::create_directory(folder / "rig");
  const auto& data = model.buffers[0].data;
  testing::WriteText(folder / "rig" / "take.bin", std::string(data.begin(), data.end()));
  const size_t uri = text.find("\"data:application/");
  ASSERT_NE(uri, std::string::npos);
  const std::string external = text.substr(0, uri) + "\"take.bin\"" + text.substr(text.find('"', uri + 1) + 1);
  const auto path = folder / "rig" / "take.gltf";
  testing::WriteText(path, external);
  ASSERT_NE(std::filesystem::current_path(), folder / "rig");

  const auto defects = ValidateFile(path);
  ASSERT_TRUE(defects) << defects.error().message;
  EXPECT_TRUE(defects->empty()) << defects->front();
  Expected<Take> read = ImportFile(path, {});
  ASSERT_TRUE(read) << read.error().message;
  EXPECT_EQ(read->animation.frame_count, take.animation.frame_count);

  std::filesystem::remove(folder / "rig" / "take.bin");
  const auto missing = ValidateFile(path);
  ASSERT_TRUE(missing);
  EXPECT_FALSE(missing->empty());
}

// What the readers refuse is a defect too: joints out of the contract's order, a BVH without motion.
TEST(Validator, WhatTheReaderRefusesIsADefect) {
  testing::ScratchFolder folder;
  const Take take = testing::SmoothRandomBodyTake(5, 0.5, 2);
  const auto json_path = folder / "t.json";
  ASSERT_TRUE(ExportFile(*FindExporter("joints"), take, {}, json_path));
  std::string text = testing::ReadText(json_path);
  const size_t neck = text.find("\"neck\"");
  ASSERT_NE(neck, std::string::npos);
  text.replace(neck, 6, "\"nack\"");
  testing::WriteText(json_path, text);
  auto defects = ValidateFile(json_path);
  ASSERT_TRUE(defects);
  EXPECT_EQ(*defects, std::vector<std::string>{"joints file: joint 2 should be 'neck'"});

  const auto bvh_path = folder / "t.bvh";
  ASSERT_TRUE(ExportFile(*FindExporter("bvh"), take, {}, bvh_path));
  text = testing::ReadText(bvh_path);
  text = text.substr(0, text.find("Frames:")) + "Frames: 0\nFrame Time: 0.0333333\n";
  testing::WriteText(bvh_path, text);
  defects = ValidateFile(bvh_path);
  ASSERT_TRUE(defects);
  EXPECT_EQ(defects->size(), 1u);
  EXPECT_NE(defects->front().find("no frames"), std::string::npos) << defects->front();
  // A joint name that is not UTF-8: well formed, but no writer could put it in JSON, so the reader refuses it.
  ASSERT_TRUE(ExportFile(*FindExporter("bvh"), take, {}, bvh_path));
  text = testing::ReadText(bvh_path);
  const size_t root = text.find("ROOT ") + 5;
  text.replace(root, text.find('\n', root) - root, "Hips\xff");
  testing::WriteText(bvh_path, text);
  defects = ValidateFile(bvh_path);
  ASSERT_TRUE(defects);
  ASSERT_EQ(defects->size(), 1u);
  EXPECT_NE(defects->front().find("UTF-8"), std::string::npos) << defects->front();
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
  // A .gltf cut inside its base64 buffer: the parser's message quotes the text near the fault, which must
  // not become a 40 kB "line".
  const auto gltf = folder / "t.gltf";
  ASSERT_TRUE(ExportFile(*FindExporter("gltf"), take, {}, gltf));
  const std::string text = testing::ReadText(gltf);
  testing::WriteText(gltf, text.substr(0, text.find("base64,") + 2000));
  const auto defects = ValidateFile(gltf);
  ASSERT_TRUE(defects);
  ASSERT_EQ(defects->size(), 1u);
  EXPECT_LT(defects->front().size(), 300u) << defects->front();
  EXPECT_EQ(defects->front().find('\n'), std::string::npos);
  Expected<Take> read = ImportFile(gltf, {});
  ASSERT_FALSE(read);
  EXPECT_LT(read.error().message.size(), 400u);
}

}  // namespace
}  // namespace vid2rig
