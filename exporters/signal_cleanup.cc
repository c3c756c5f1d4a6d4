#include "exporters/signal_cleanup.h"

#include <atomic>
#include <climits>
#include <csignal>
#include <cstring>
#include <ctime>
#include <string>

#include <pthread.h>
#include <sys/wait.h>
#include <unistd.h>

namespace vid2rig {
namespace {

// A fixed table of C strings, as a handler may only call async-signal-safe functions (unlink, rmdir, kill,
// waitpid, nanosleep; not std::filesystem, nor malloc). A slot is claimed, then its path written, then
// marked ready. The handler, on whichever thread the signal lands (OpenCV and FFmpeg start their own),
// claims a ready slot before reading it, and a release waits for that: a path is never read half-written.
constexpr int kSlots = 64;
enum SlotState : int { kFree, kWriting, kReady, kRemoving };
char g_path[kSlots][PATH_MAX];
std::atomic<int> g_state[kSlots];
std::atomic<pid_t> g_child{0};  // the running child (Blender), stopped first so it writes nothing more
std::atomic<int> g_held{0};     // live SignalsHeld, on any thread: a handler on another thread waits for them
std::atomic<bool> g_cleaning{false};
thread_local int t_held = 0;  // SignalsHeld alive on this thread: a handler elsewhere is waiting for it
constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};
static_assert(std::atomic<int>::is_always_lock_free && std::atomic<pid_t>::is_always_lock_free &&
                  std::atomic<bool>::is_always_lock_free,
              "the signal handler reads these");

// SIGTERM, then up to 2 s for it to end (Blender saves nothing on the way out), then SIGKILL.
void StopChild(pid_t pid) {
  kill(pid, SIGTERM);
  const timespec tick{0, 20'000'000};
  for (int i = 0; i < 100; ++i) {
    if (waitpid(pid, nullptr, WNOHANG) != 0) return;
    nanosleep(&tick, nullptr);
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}

extern "C" void RemoveAndDie(int signal_number) {
  // A second signal, on another thread while the first is cleaning up: the first one ends the process.
  if (g_cleaning.exchange(true)) {
    for (;;) pause();
  }
  // A commit or a spawn that holds the signals back on its thread (TBB's workers do not) finishes first:
  // microseconds, and never more than 2 s.
  const timespec millisecond{0, 1'000'000};
  for (int i = 0; i < 2000 && g_held.load() > 0; ++i) nanosleep(&millisecond, nullptr);
  if (const pid_t child = g_child.exchange(0); child > 0) StopChild(child);
  for (int pass = 0; pass < 2; ++pass) {  // files first, then their folders (empty by then)
    for (int slot = 0; slot < kSlots; ++slot) {
      int ready = kReady;
      if (!g_state[slot].compare_exchange_strong(ready, kRemoving)) continue;
      if (pass == 0) unlink(g_path[slot]);
      else rmdir(g_path[slot]);
      g_state[slot].store(kReady);
    }
  }
  // Raised again with the default action, the signal (blocked inside its handler) ends the process as
  // soon as the handler returns, with the status a shell expects of Ctrl-C.
  for (int handled : kSignals) std::signal(handled, SIG_DFL);
  std::raise(signal_number);
}

}  // namespace

void RemoveTemporariesOnSignal() {
  struct sigaction action {};
  action.sa_handler = RemoveAndDie;
  sigemptyset(&action.sa_mask);
  for (int signal_number : kSignals) sigaddset(&action.sa_mask, signal_number);  // no second one mid-clean-up
  for (int signal_number : kSignals) {
    struct sigaction old {};
    // A signal the caller ignores stays ignored (nohup, a script's background job).
    if (sigaction(signal_number, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    sigaction(signal_number, &action, nullptr);
  }
}

void RemovedOnSignal::Add(const std::filesystem::path& path) {
  // A handler cleaning up on another thread may have passed the table: make no new file. Under a hold the
  // handler is still waiting for it, so the commit goes on (pausing there would split it).
  if (t_held == 0 && g_cleaning.load()) {
    for (;;) pause();
  }
  const std::string name = path.string();
  if (name.size() >= PATH_MAX) return;
  for (int slot = 0; slot < kSlots; ++slot) {
    int expected = kFree;
    if (!g_state[slot].compare_exchange_strong(expected, kWriting)) continue;
    std::memcpy(g_path[slot], name.c_str(), name.size() + 1);
    g_state[slot].store(kReady);
    slots_.push_back(slot);
    return;
  }
}

RemovedOnSignal::~RemovedOnSignal() {
  for (int slot : slots_) {
    int ready = kReady;
    while (!g_state[slot].compare_exchange_weak(ready, kFree)) ready = kReady;  // wait out a handler's read
  }
}

ChildStoppedOnSignal::ChildStoppedOnSignal(int pid) { g_child.store(pid); }
ChildStoppedOnSignal::~ChildStoppedOnSignal() { g_child.store(0); }

SignalsHeld::SignalsHeld() {
  sigset_t held;
  sigemptyset(&held);
  for (int signal_number : kSignals) sigaddset(&held, signal_number);
  pthread_sigmask(SIG_BLOCK, &held, &previous_mask_);
  ++g_held;  // after the block: a handler on this thread would wait for itself
  // A handler already cleaning up on another thread (it saw no hold): start no commit or spawn under it;
  // it ends the process. (Either it sees the count, or this sees the flag.)
  if (g_cleaning.load()) {
    --g_held;
    for (;;) pause();
  }
  ++t_held;
}
SignalsHeld::~SignalsHeld() {
  --t_held;
  --g_held;
  // A handler on another thread waited for this hold and now cleans up: it ends the process, which must
  // not go on to exit on its own (with status 0) first.
  if (g_cleaning.load()) {
    for (;;) pause();
  }
  pthread_sigmask(SIG_SETMASK, &previous_mask_, nullptr);
}

}  // namespace vid2rig
