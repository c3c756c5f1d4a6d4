#include "exporters/registry.h"

#include <set>

#include <gtest/gtest.h>

#include "exporters/test_files.h"
#include "skeleton/forward_kinematics.h"
#include "skeleton/test_util.h"

namespace vid2rig {
namespace {

TEST(Registry, LooksUpByIdAndExtension) {
  ASSERT_NE(FindExporter("glb"), nullptr);
  EXPECT_EQ(FindExporter("glb")->extension, ".glb");
  EXPECT_EQ(FindExporterByExtension(".BVH"), FindExporter("bvh"));
  EXPECT_EQ(FindExporterByExtension("fbx"), FindExporter("fbx"));
  EXPECT_EQ(FindExporterByExtension(".json"), FindExporter("joints"));
  EXPECT_EQ(FindExporterByExtension(".obj"), nullptr);
  EXPECT_EQ(FindExporter("nope"), nullptr);
  EXPECT_EQ(FindImporterByExtension(".glb")->id, "glb");
  EXPECT_EQ(FindImporterByExtension(".mp4"), nullptr);
}

TEST(Registry, TableHasUniqueIdsAndExtensionsAndEveryRowWorks) {
  std::set<std::string_view> ids, extensions;
  for (const ExporterEntry& e : Exporters()) {
    EXPECT_TRUE(ids.insert(e.id).second) << e.id;
    EXPECT_TRUE(extensions.insert(e.extension).second) << e.extension;
    EXPECT_NE(e.write, nullptr);
    EXPECT_FALSE(e.description.empty());
  }
  for (const ImporterEntry& e : Importers()) EXPECT_NE(e.read, nullptr) << e.id;
}

// A writer that writes half a file and then fails, like a crash mid-export.
Status FailingWriter(const Take&, const ExportOptions&, std::ostream& out) {
  out << "HIERARCHY\nROOT half";
  return MakeError(ErrorKind::kOutput, "simulated failure");
}

TEST(Registry, FailedExportLeavesNoPartialFileAndKeepsTheOldOne) {
  testing::ScratchFolder folder;
  const Take take = testing::SmoothRandomBodyTake(3, 0.2, 1);
  const ExporterEntry failing{"fail", ".bvh", "fails", false, &FailingWriter};
  EXPECT_FALSE(ExportFile(failing, take, {}, folder / "new.bvh"));
  EXPECT_FALSE(std::filesystem::exists(folder / "new.bvh"));
  testing::WriteText(folder / "old.bvh", "precious");
  const Status status = ExportFile(failing, take, {}, folder / "old.bvh");
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kOutput);
  EXPECT_EQ(testing::ReadText(folder / "old.bvh"), "precious");
  EXPECT_EQ(testing::FileCount(folder.path()), 1);  // no temporary left behind
}

TEST(Registry, ExportReplacesAnExistingFileWhole) {
  testing::ScratchFolder folder;
  const Take take = testing::SmoothRandomBodyTake(3, 0.2, 1);
  testing::WriteText(folder / "out.bvh", "old");
  ASSERT_TRUE(ExportFile(*FindExporter("bvh"), take, {}, folder / "out.bvh"));
  EXPECT_EQ(testing::ReadText(folder / "out.bvh").rfind("HIERARCHY", 0), 0u);
  EXPECT_EQ(testing::FileCount(folder.path()), 1);
}

TEST(Registry, RefusesMissingFoldersAndFolderTargets) {
  testing::ScratchFolder folder;
  const Take take = testing::SmoothRandomBodyTake(2, 0.2, 1);
  const Status missing = ExportFile(*FindExporter("bvh"), take, {}, folder / "no/such/dir/x.bvh");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("does not exist"), std::string::npos);
  EXPECT_FALSE(ExportFile(*FindExporter("bvh"), take, {}, folder.path()));
}

TEST(Registry, ImportFileRefusesMissingEmptyAndUnknownFiles) {
  testing::ScratchFolder folder;
  EXPECT_EQ(ImportFile(folder / "none.bvh", {}).error().kind, ErrorKind::kInput);
  testing::WriteText(folder / "empty.bvh", "");
  const auto empty = ImportFile(folder / "empty.bvh", {});
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().message.find("empty"), std::string::npos);
  testing::WriteText(folder / "x.obj", "v 0 0 0");
  EXPECT_NE(ImportFile(folder / "x.obj", {}).error().message.find("unknown input format"), std::string::npos);
}

// Every command reads its inputs through CheckInputFile, so each case has one message.
TEST(Registry, CheckInputFileNamesWhatIsWrong) {
  testing::ScratchFolder folder;
  const auto message_of = [](const std::filesystem::path& path) {
    const Status status = CheckInputFile(path);
    return status ? std::string("ok") : status.error().message;
  };
  EXPECT_EQ(message_of(folder / "none.bvh"), (folder / "none.bvh").string() + ": no such file");
  EXPECT_EQ(message_of(folder.path()), folder.path().string() + ": is a folder");
  testing::WriteText(folder / "empty.mp4", "");
  EXPECT_EQ(message_of(folder / "empty.mp4"), (folder / "empty.mp4").string() + ": file is empty");
  testing::WriteText(folder / "x.bvh", "HIERARCHY");
  EXPECT_EQ(message_of(folder / "x.bvh"), "ok");
}

// All or none: the second writer's failure leaves the first target's older file as it was.
TEST(Registry, ExportFilesWritesAllOrNone) {
  testing::ScratchFolder folder;
  const Take take = testing::SmoothRandomBodyTake(3, 0.2, 1);
  const ExporterEntry failing{"fail", ".bvh", "fails", false, &FailingWriter};
  testing::WriteText(folder / "a.glb", "older");
  const ExportTarget targets[] = {{FindExporter("glb"), folder / "a.glb"}, {&failing, folder / "b.bvh"}};
  const Status status = ExportFiles(targets, take, {});
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().message, (folder / "b.bvh").string() + ": simulated failure");
  EXPECT_EQ(testing::ReadText(folder / "a.glb"), "older");
  EXPECT_EQ(testing::FileCount(folder.path()), 1);
  const ExportTarget good[] = {{FindExporter("glb"), folder / "a.glb"}, {FindExporter("bvh"), folder / "b.bvh"}};
  ASSERT_TRUE(ExportFiles(good, take, {}));
  EXPECT_NE(testing::ReadText(folder / "a.glb"), "older");
  EXPECT_EQ(testing::FileCount(folder.path()), 2);
}

TEST(Registry, BvhExportThenImportKeepsPositions) {
  testing::ScratchFolder folder;
  const Take take = testing::SmoothRandomBodyTake(20, 0.9, 3);
  ASSERT_TRUE(ExportFile(*FindExporter("bvh"), take, {}, folder / "t.bvh"));
  const auto back = ImportFile(folder / "t.bvh", {});  // metres guessed from a 1.75 m figure
  ASSERT_TRUE(back) << back.error().message;
  const auto a = AllJointPositions(take.skeleton, take.animation);
  const auto b = AllJointPositions(back->skeleton, back->animation);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_LT(glm::distance(a[i], b[i]), 1e-4);
}

}  // namespace
}  // namespace vid2rig
