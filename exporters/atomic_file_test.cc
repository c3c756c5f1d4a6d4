#include "exporters/atomic_file.h"

#include <csignal>
#include <fstream>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "exporters/signal_cleanup.h"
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

TEST(WriteAtomically, ASymlinkIsWrittenThroughAndPermissionsAreKept) {
  testing::ScratchFolder folder;
  fs::create_directory(folder / "takes");
  const fs::path target = folder / "takes" / "take_003.bvh", link = folder / "latest.bvh";
  ASSERT_TRUE(WriteText(target, "old"));
  fs::permissions(target, fs::perms::owner_read | fs::perms::owner_write);  // 0600: a private take
  fs::create_symlink(fs::path("takes") / "take_003.bvh", link);  // relative, as `ln -s` makes them
  ASSERT_TRUE(WriteAtomically(link, [&](const fs::path& temporary) {
    // Private while it is written, too.
    EXPECT_EQ(fs::status(temporary).permissions(), fs::perms::owner_read | fs::perms::owner_write);
    EXPECT_EQ(temporary.parent_path(), target.parent_path());  // beside the target, for an atomic rename
    return WriteText(temporary, "new");
  }));
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(testing::ReadText(target), "new");
  EXPECT_EQ(fs::status(target).permissions(), fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(FilesIn(folder / "takes"), 1u);
  EXPECT_EQ(FilesIn(folder.path()), 2u);

  // A link to a file not there yet (dangling) makes that file.
  const fs::path dangling = folder / "next.bvh";
  fs::create_symlink(fs::path("takes") / "take_004.bvh", dangling);
  ASSERT_TRUE(WriteAtomically(dangling, [](const fs::path& temporary) { return WriteText(temporary, "next"); }));
  EXPECT_TRUE(fs::is_symlink(dangling));
  EXPECT_EQ(testing::ReadText(folder / "takes" / "take_004.bvh"), "next");

  // A loop of links is no file to write: refused before writing, and nothing is left.
  fs::create_symlink("loop_b.bvh", folder / "loop_a.bvh");
  fs::create_symlink("loop_a.bvh", folder / "loop_b.bvh");
  bool called = false;
  const Status loop = WriteAtomically(folder / "loop_a.bvh", [&](const fs::path&) {
    called = true;
    return Status{};
  });
  ASSERT_FALSE(loop);
  EXPECT_EQ(loop.error().kind, ErrorKind::kOutput);
  EXPECT_NE(loop.error().message.find("symlinks do not end in a file"), std::string::npos) << loop.error().message;
  EXPECT_FALSE(called);
  // A link into a folder that is not there: the folder named, before writing.
  fs::create_symlink(fs::path("gone") / "x.bvh", folder / "gone.bvh");
  const Status gone = WriteAtomically(folder / "gone.bvh", [&](const fs::path&) {
    called = true;
    return Status{};
  });
  ASSERT_FALSE(gone);
  EXPECT_NE(gone.error().message.find("does not exist"), std::string::npos) << gone.error().message;
  EXPECT_FALSE(called);

  // Two links to one file that is not there yet name one output.
  fs::create_symlink(fs::path("takes") / "take_005.bvh", folder / "one.bvh");
  fs::create_symlink(fs::path("takes") / "take_005.bvh", folder / "other.bvh");
  const std::vector<fs::path> both = {folder / "one.bvh", folder / "other.bvh"};
  const Status twice = WriteAtomically(both, [&](std::span<const fs::path>) {
    called = true;
    return Status{};
  });
  ASSERT_FALSE(twice);
  EXPECT_EQ(twice.error().kind, ErrorKind::kUsage);
  EXPECT_FALSE(called);

  // A read-only file is replaced like any other (the rename needs the folder's permission, not the file's):
  // its temporary is the owner's, writable, and the new file read-only again.
  const fs::path read_only = folder / "read_only.bvh";
  ASSERT_TRUE(WriteText(read_only, "old"));
  fs::permissions(read_only, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  ASSERT_TRUE(WriteAtomically(read_only, [&](const fs::path& temporary) {
    EXPECT_EQ(fs::status(temporary).permissions(), fs::perms::owner_read | fs::perms::owner_write);
    return WriteText(temporary, "new");
  }));
  EXPECT_EQ(testing::ReadText(read_only), "new");
  EXPECT_EQ(fs::status(read_only).permissions(), fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);

  // A group-writable file stays so.
  const fs::path shared = folder / "shared.bvh";
  ASSERT_TRUE(WriteText(shared, "old"));
  const fs::perms group_rw = fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                             fs::perms::group_write | fs::perms::others_read;
  fs::permissions(shared, group_rw);
  ASSERT_TRUE(WriteAtomically(shared, [](const fs::path& temporary) { return WriteText(temporary, "new"); }));
  EXPECT_EQ(fs::status(shared).permissions(), group_rw);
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

TEST(WriteAtomically, SeveralFilesAreAllReplacedOrNoneIs) {
  testing::ScratchFolder folder;
  const std::vector<fs::path> paths = {folder / "clip.mp4", folder / "clip.truth.json"};
  ASSERT_TRUE(WriteText(paths[0], "old video"));
  const auto write_both = [&](std::span<const fs::path> temporaries) -> Status {
    EXPECT_EQ(temporaries.size(), 2u);
    if (auto status = WriteText(temporaries[0], "new video"); !status) return status;
    return WriteText(temporaries[1], "new truth");
  };
  // The writer fails after the first file: nothing changes.
  const Status failed = WriteAtomically(paths, [&](std::span<const fs::path> temporaries) -> Status {
    EXPECT_TRUE(WriteText(temporaries[0], "new video"));
    return MakeError(ErrorKind::kOutput, "disk full");
  });
  ASSERT_FALSE(failed);
  EXPECT_EQ(testing::ReadText(paths[0]), "old video");
  EXPECT_FALSE(fs::exists(paths[1]));
  EXPECT_EQ(FilesIn(folder.path()), 1u);
  // A rename that fails (here: the truth's name taken by a folder after the checks) puts the video back.
  const Status rename_failed = WriteAtomically(paths, [&](std::span<const fs::path> temporaries) -> Status {
    fs::create_directory(paths[1]);
    fs::create_directory(paths[1] / "inside");  // a non-empty folder cannot be renamed over
    return write_both(temporaries);
  });
  ASSERT_FALSE(rename_failed);
  EXPECT_EQ(testing::ReadText(paths[0]), "old video");
  fs::remove_all(paths[1]);
  EXPECT_EQ(FilesIn(folder.path()), 1u) << "temporaries or backups left behind";
  // Success replaces both and leaves nothing else.
  ASSERT_TRUE(WriteAtomically(paths, write_both));
  EXPECT_EQ(testing::ReadText(paths[0]), "new video");
  EXPECT_EQ(testing::ReadText(paths[1]), "new truth");
  EXPECT_EQ(FilesIn(folder.path()), 2u);
}

// The probe that lets convert refuse an output folder before a long conversion, not after it.
TEST(CanCreateFilesIn, TriesAndLeavesNothing) {
  testing::ScratchFolder folder;
  EXPECT_TRUE(CanCreateFilesIn(folder.path()));
  EXPECT_EQ(FilesIn(folder.path()), 0u) << "the probe was left";
  EXPECT_FALSE(CanCreateFilesIn(folder / "missing"));
  EXPECT_FALSE(CanCreateFilesIn("/proc"));  // a pseudo file system takes no new files, even from root
}

TEST(WriteAtomically, TheSameFileTwiceIsRefused) {
  testing::ScratchFolder folder;
  const std::vector<fs::path> paths = {folder / "clip.mp4", folder.path() / "." / "clip.mp4"};
  const Status status = WriteAtomically(paths, [](std::span<const fs::path>) -> Status { return {}; });
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().kind, ErrorKind::kUsage);
}

TEST(SameFile, SpellingsAndHardLinksOfOneFileAgree) {
  testing::ScratchFolder folder;
  const fs::path file = folder / "a.bvh";
  ASSERT_TRUE(WriteText(file, "x"));
  fs::create_hard_link(file, folder / "link.bvh");
  EXPECT_TRUE(SameFile(file, folder.path() / "." / "a.bvh"));
  EXPECT_TRUE(SameFile(file, folder / "link.bvh"));
  EXPECT_TRUE(SameFile(folder / "new.glb", folder.path() / "sub" / ".." / "new.glb"));  // neither exists
  EXPECT_FALSE(SameFile(file, folder / "b.bvh"));
  EXPECT_FALSE(SameFile(folder / "new.glb", folder / "other.glb"));
}

TEST(WriteAtomically, AnExceptionRemovesTheTemporariesAndPropagates) {
  testing::ScratchFolder folder;
  const fs::path path = folder / "plate.png";
  ASSERT_TRUE(WriteText(path, "old"));
  EXPECT_THROW(WriteAtomically(path,
                               [](const fs::path& temporary) -> Status {
                                 EXPECT_TRUE(WriteText(temporary, "half"));
                                 throw std::runtime_error("codec failed");
                               }),
               std::runtime_error);
  EXPECT_EQ(testing::ReadText(path), "old");
  EXPECT_EQ(FilesIn(folder.path()), 1u);
}

// Ctrl-C while the outputs are being written (a long FBX export) used to leave the hidden temporaries.
// The death test's child gets the signal mid-write; the folder then holds only the old file. It must be
// forked (gtest's default "fast" style), sharing this folder: a re-executed child would make its own,
// named by its pid, and the test would pass without the handler.
TEST(WriteAtomicallyDeathTest, ASignalMidWriteRemovesTheTemporariesAndStillKills) {
  ASSERT_EQ(GTEST_FLAG_GET(death_test_style), "fast");
  testing::ScratchFolder folder;
  const fs::path paths[] = {folder / "walk.bvh", folder / "walk.glb"};
  ASSERT_TRUE(WriteText(paths[0], "old"));
  EXPECT_EXIT(
      {
        std::signal(SIGINT, SIG_DFL);  // ignored when the suite runs as a script's background job
        RemoveTemporariesOnSignal();
        (void)WriteAtomically(paths, [](std::span<const fs::path> temporaries) -> Status {
          for (const fs::path& temporary : temporaries) (void)WriteText(temporary, "half");
          std::raise(SIGINT);
          return {};
        });
        std::exit(0);  // not reached: the signal still ends the process
      },
      ::testing::KilledBySignal(SIGINT), "");
  EXPECT_EQ(testing::ReadText(paths[0]), "old");
  EXPECT_EQ(FilesIn(folder.path()), 1u) << "a temporary was left";
}

}  // namespace
}  // namespace vid2rig
