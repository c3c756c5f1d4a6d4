#include "exporters/signal_cleanup.h"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <functional>
#include <optional>
#include <string>
#include <thread>

#include <sys/types.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "exporters/process.h"
#include "exporters/test_files.h"

namespace vid2rig {
namespace {

namespace fs = std::filesystem;

// Death tests fork (gtest's default "fast" style): the child shares the parent's scratch folder, which a
// re-executed child would create anew under its own pid (and the tests would pass without the handler).
class RemovedOnSignalDeathTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(GTEST_FLAG_GET(death_test_style), "fast"); }
};

// The FBX exporter's case: a scratch folder registered before its files. A signal removes the files, then
// the emptied folder, and still ends the process by that signal; a path nobody registered stays.
TEST_F(RemovedOnSignalDeathTest, ASignalRemovesFilesThenTheirFolderAndStillKills) {
  testing::ScratchFolder folder;
  const fs::path scratch = folder / "scratch", kept = folder / "kept.txt";
  testing::WriteText(kept, "mine");
  EXPECT_EXIT(
      {
        RemoveTemporariesOnSignal();
        fs::create_directory(scratch);
        RemovedOnSignal on_signal;
        on_signal.Add(scratch);
        for (const char* name : {"take.glb", "blender.log"}) {
          testing::WriteText(scratch / name, "half");
          on_signal.Add(scratch / name);
        }
        std::raise(SIGTERM);
        std::exit(0);  // not reached
      },
      ::testing::KilledBySignal(SIGTERM), "");
  EXPECT_FALSE(fs::exists(scratch));
  EXPECT_EQ(testing::ReadText(kept), "mine");
}

// Blender is running when the signal comes (here a shell that signals its parent, then waits as Blender
// would): the child is stopped before the scratch is removed, so nothing writes into it afterwards, and
// no Blender is left running. The shell signals at once, maybe before RunProcess has named it to the
// handler: RunProcess holds the signals back until it has (under load this failed without that).
TEST_F(RemovedOnSignalDeathTest, TheRunningChildIsStoppedFirst) {
  testing::ScratchFolder folder;
  const fs::path scratch = folder / "scratch", pid_file = folder / "child.pid";
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EXIT(
      {
        RemoveTemporariesOnSignal();
        fs::create_directory(scratch);
        RemovedOnSignal on_signal;
        on_signal.Add(scratch);
        on_signal.Add(scratch / "blender.log");
        (void)RunProcess({"sh", "-c", "echo $$ > '" + pid_file.string() + "'; kill -TERM $PPID; exec sleep 30"},
                         scratch / "blender.log");
        std::exit(0);  // not reached
      },
      ::testing::KilledBySignal(SIGTERM), "");
  // A child left running keeps gtest's pipe open, and the death test then waits out its 30 s.
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
  EXPECT_FALSE(fs::exists(scratch));
  const pid_t child = static_cast<pid_t>(std::stol(testing::ReadText(pid_file)));
  ASSERT_GT(child, 0);
  errno = 0;
  EXPECT_NE(kill(child, 0), 0) << "the child still runs";
  EXPECT_EQ(errno, ESRCH);
}

// In a death test's child: a commit (a hold, `output` written and registered) during which a worker thread
// gets SIGTERM; `inside` then runs, still in the hold. The worker starts before the hold, as OpenCV's TBB
// workers do (a thread takes its creator's signal mask), so the handler runs there and ends the process.
[[noreturn]] void SignalAWorkerDuringACommit(const fs::path& output, const std::function<void(RemovedOnSignal&)>& inside) {
  RemoveTemporariesOnSignal();
  std::atomic<bool> go{false};
  std::atomic<bool> raising{false};
  std::thread([&] {
    while (!go) std::this_thread::yield();
    raising = true;
    std::raise(SIGTERM);
  }).detach();
  {
    std::optional<SignalsHeld> held(std::in_place);
    RemovedOnSignal pending;
    testing::WriteText(output, "committed");
    pending.Add(output);
    go = true;
    while (!raising) std::this_thread::yield();
    inside(pending);
  }  // `pending` released, then `held`
  for (;;) pause();
}

// A commit holds the signals back on its thread, but a signal may land on another one: that handler
// waits for the commit, which releases its paths (renamed into place) before it lets signals through.
// Here the commit's "temporary" stays on disk, as a renamed output would.
TEST_F(RemovedOnSignalDeathTest, AHandlerOnAnotherThreadWaitsForAHeldCommit) {
  testing::ScratchFolder folder;
  const fs::path output = folder / "walk.bvh";
  EXPECT_EXIT(SignalAWorkerDuringACommit(output,
                                         [&](RemovedOnSignal&) {
                                           std::this_thread::sleep_for(std::chrono::milliseconds(200));
                                           if (!fs::exists(output)) std::exit(3);  // the handler did not wait
                                         }),
              ::testing::KilledBySignal(SIGTERM), "");
  EXPECT_EQ(testing::ReadText(output), "committed");
}

// The commit registers a backup while the handler on another thread already waits for it: the commit
// goes on (pausing there would leave the handler to time out after 2 s and split the set), and the process
// then dies by the signal within a fraction of that, its committed output intact.
TEST_F(RemovedOnSignalDeathTest, ACommitRegistersPathsWhileAHandlerWaitsForIt) {
  testing::ScratchFolder folder;
  const fs::path output = folder / "walk.bvh";
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EXIT(SignalAWorkerDuringACommit(output,
                                         [&](RemovedOnSignal& pending) {
                                           std::this_thread::sleep_for(std::chrono::milliseconds(50));  // it waits now
                                           pending.Add(folder / ".walk.bvh.old");  // as for an existing output
                                         }),
              ::testing::KilledBySignal(SIGTERM), "");
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(1500));
  EXPECT_EQ(testing::ReadText(output), "committed");
}

// Once its owner is done with them (the object gone), a path is the owner's again: a later signal leaves it.
// And a signal the caller ignores (nohup) stays ignored: the process lives on.
TEST_F(RemovedOnSignalDeathTest, APathIsNoLongerRemovedOnceReleased) {
  testing::ScratchFolder folder;
  const fs::path output = folder / "walk.bvh";
  EXPECT_EXIT(
      {
        std::signal(SIGINT, SIG_DFL);  // ignored when the suite runs as a script's background job
        RemoveTemporariesOnSignal();
        testing::WriteText(output, "renamed into place");
        std::optional<RemovedOnSignal> on_signal(std::in_place);
        on_signal->Add(output);
        on_signal.reset();
        std::raise(SIGINT);
        std::exit(0);
      },
      ::testing::KilledBySignal(SIGINT), "");
  EXPECT_EQ(testing::ReadText(output), "renamed into place");
  EXPECT_EXIT(
      {
        std::signal(SIGHUP, SIG_IGN);
        RemoveTemporariesOnSignal();
        std::raise(SIGHUP);
        std::exit(7);
      },
      ::testing::ExitedWithCode(7), "");
}

}  // namespace
}  // namespace vid2rig
