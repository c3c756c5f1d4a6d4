// exporters/signal_cleanup.h — files that Ctrl-C must not leave behind: the hidden temporaries of an atomic
// write, the FBX exporter's scratch folder.
#pragma once

#include <csignal>
#include <filesystem>
#include <vector>

namespace vid2rig {

// Makes SIGINT, SIGTERM and SIGHUP (Ctrl-C, kill, a closed terminal) stop the child process that a
// ChildStoppedOnSignal names and remove the paths that RemovedOnSignal objects hold, before the process
// dies of the signal as it would have. A signal already ignored (nohup) stays ignored. For programs (the
// vid2rig command line) to call once, at start: a library should not take over a process's signals.
void RemoveTemporariesOnSignal();

// Paths removed on a signal (once RemoveTemporariesOnSignal is on) while this object lives; removing them
// otherwise is the owner's job. Files are unlinked first, then folders (empty by then) removed, so a
// folder may be added before its files. Up to 64 paths at a time in the process: a path beyond that, or
// too long for the handler's table, is not covered. Thread-safe.
class RemovedOnSignal {
 public:
  RemovedOnSignal() = default;
  RemovedOnSignal(const RemovedOnSignal&) = delete;
  RemovedOnSignal& operator=(const RemovedOnSignal&) = delete;
  ~RemovedOnSignal();

  void Add(const std::filesystem::path& path);

 private:
  std::vector<int> slots_;  // of the handler's table
};

// While it lives, `pid` (a child this process waits for: Blender) is stopped on a signal before the paths
// are removed, so that it writes no more into them: SIGTERM, then SIGKILL after 2 s. One child at a time.
// Create it under a SignalsHeld taken before the spawn: a signal between the spawn and this would find no
// child to stop.
class ChildStoppedOnSignal {
 public:
  explicit ChildStoppedOnSignal(int pid);
  ChildStoppedOnSignal(const ChildStoppedOnSignal&) = delete;
  ChildStoppedOnSignal& operator=(const ChildStoppedOnSignal&) = delete;
  ~ChildStoppedOnSignal();
};

// Holds back the handled signals while it lives: on this thread they arrive when it ends, and a handler
// that runs on another thread (OpenCV's TBB workers do not block them) waits for it, up to 2 s. Keep it to
// a few system calls. `previous_mask` is the mask to give a spawned child, so that it does not start with
// them blocked.
class SignalsHeld {
 public:
  SignalsHeld();
  SignalsHeld(const SignalsHeld&) = delete;
  SignalsHeld& operator=(const SignalsHeld&) = delete;
  ~SignalsHeld();
  const sigset_t& previous_mask() const { return previous_mask_; }

 private:
  sigset_t previous_mask_;
};

}  // namespace vid2rig
