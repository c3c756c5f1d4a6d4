#include "exporters/atomic_file.h"

#include <fstream>

#include <gtest/gtest.h>

#include "exporters/test_files.h"

namespace vid2rig {
namespace {

namespace fs = std::filesystem;

Status WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  return out ? Status{} : MakeError(ErrorKind::kOutput, "write failed");
}

size_t FilesIn(const fs::path& folder) {
  size_t count = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(folder)) ++count;
  return count;
}

TEST(WriteAtomically, ReplacesTheFileOnlyWhenTheWriterSucceeds) {
  testing::ScratchFolder folder;
  const fs::path path = folder / "clip.mp4";
  ASSERT_TRUE(WriteText(path, "old"));
  fs::path seen;
  const Status failed = WriteAtomically(path, [&](const fs::path& temporary) -> Status {
    seen = temporary;
    EXPECT_TRUE(WriteText(temporary, "half a vid"));
    return MakeError(ErrorKind::kInput, "the mocap ran out");
  });
  ASSERT_FALSE(failed);
  EXPECT_EQ(failed.error().message, "the mocap ran out");
  EXPECT_EQ(testing::ReadText(path), "old");
  EXPECT_FALSE(fs::exists(seen));
  EXPECT_EQ(FilesIn(folder.path()), 1u);

  const Status written = WriteAtomically(path, [&](const fs::path& temporary) -> Status {
    seen = temporary;
    return WriteText(temporary, "new");
  });
  ASSERT_TRUE(written);
  EXPECT_EQ(testing::ReadText(path), "new");
  EXPECT_EQ(FilesIn(folder.path()), 1u);
  // Beside the target, hidden, with its extension (writers that pick the container by it).
  EXPECT_EQ(seen.parent_path(), path.parent_path());
  EXPECT_EQ(seen.filename().string().front(), '.');
  EXPECT_EQ(seen.extension(), ".mp4");
}

TEST(WriteAtomically, AMissingFolderOrAFolderInTheWayFailsWithoutWriting) {
  testing::ScratchFolder folder;
  bool called = false;
  const auto writer = [&](const fs::path&) -> Status {
    called = true;
    return {};
  };
  const Status missing = WriteAtomically(folder / "no/such/folder/out.bvh", writer);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("does not exist"), std::string::npos);
  fs::create_directory(folder / "taken.bvh");
  const Status in_the_way = WriteAtomically(folder / "taken.bvh", writer);
  ASSERT_FALSE(in_the_way);
  EXPECT_NE(in_the_way.error().message.find("is a folder"), std::string::npos);
  EXPECT_FALSE(called);
}

}  // namespace
}  // namespace vid2rig
