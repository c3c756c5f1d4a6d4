#include "exporters/process.h"

#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include "exporters/signal_cleanup.h"

extern char** environ;

namespace vid2rig {

std::string FindOnPath(const std::string& name) {
  if (name.empty()) return {};
  if (name.find('/') != std::string::npos) return access(name.c_str(), X_OK) == 0 ? name : std::string();
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::string candidate = (dir.empty() ? std::string(".") : dir) + "/" + name;
    if (access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return {};
}

std::vector<std::string> EnvironmentForSystemPython() {
  std::vector<std::string> environment;
  for (char** e = environ; *e; ++e) {
    const std::string entry(*e);
    if (entry.rfind("PYTHONHOME=", 0) == 0 || entry.rfind("PYTHONPATH=", 0) == 0 ||
        entry.rfind("VIRTUAL_ENV=", 0) == 0) {
      continue;
    }
    if (entry.rfind("PATH=", 0) == 0) {
      std::stringstream dirs(entry.substr(5));
      std::string dir, path;
      while (std::getline(dirs, dir, ':')) {
        if (dir.find("/.pyenv/") != std::string::npos || dir.find("/venv/") != std::string::npos) continue;
        path += (path.empty() ? "" : ":") + dir;
      }
      environment.push_back("PATH=" + path);
      continue;
    }
    environment.push_back(entry);
  }
  return environment;
}

Expected<int> RunProcess(const std::vector<std::string>& argv, const std::filesystem::path& log_path,
                         const std::vector<std::string>* environment) {
  if (argv.empty()) return MakeError(ErrorKind::kInternal, "RunProcess: no command");
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> env;
  if (environment) {
    for (const std::string& e : *environment) env.push_back(const_cast<char*>(e.c_str()));
    env.push_back(nullptr);
  }
  pid_t pid = 0;
  int rc = 0;
  std::optional<ChildStoppedOnSignal> stopped_on_signal;  // Ctrl-C: it must not write into removed scratch
  {
    const SignalsHeld held;  // until the handler knows the child
    posix_spawnattr_t attributes;
    posix_spawnattr_init(&attributes);
    posix_spawnattr_setsigmask(&attributes, &held.previous_mask());
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGMASK);
    rc = posix_spawnp(&pid, args[0], &actions, &attributes, args.data(), environment ? env.data() : environ);
    posix_spawnattr_destroy(&attributes);
    if (rc == 0) stopped_on_signal.emplace(pid);
  }
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return MakeError(ErrorKind::kInternal, fmt::format("cannot start {}", argv[0]));
  // Waited for without reaping first, so that the signal handler never names a pid already reused.
  siginfo_t info{};
  while (waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOWAIT) < 0) {
    if (errno != EINTR) return MakeError(ErrorKind::kInternal, fmt::format("lost track of {}", argv[0]));
  }
  stopped_on_signal.reset();
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return MakeError(ErrorKind::kInternal, fmt::format("lost track of {}", argv[0]));
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::string LastErrorLine(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line, last, last_error;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    last = line;
    if (line.find("rror") != std::string::npos || line.find("vid2rig:") != std::string::npos) last_error = line;
  }
  return last_error.empty() ? last : last_error;
}

}  // namespace vid2rig
