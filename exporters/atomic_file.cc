#include "exporters/atomic_file.h"

#include <atomic>
#include <cerrno>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include "exporters/signal_cleanup.h"

namespace vid2rig {
namespace {

namespace fs = std::filesystem;

Status CheckTarget(const fs::path& path) {
  const fs::path directory = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(directory, ec)) {
    return MakeError(ErrorKind::kOutput,
                     fmt::format("cannot write {}: folder {} does not exist", path.string(), directory.string()));
  }
  if (fs::is_directory(path, ec)) {
    return MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: it is a folder", path.string()));
  }
  return {};
}

// A hidden name beside `path`, unique in this process; `tag` tells temporaries from backups.
fs::path Beside(const fs::path& path, const char* tag) {
  static std::atomic<int> counter{0};
  const fs::path directory = path.has_parent_path() ? path.parent_path() : fs::path(".");
  return directory / fmt::format(".{}.{}-{}.{}{}", path.filename().string(), getpid(), counter++, tag,
                                 path.extension().string());
}

}  // namespace

Expected<fs::path> WrittenPath(const fs::path& path) {
  constexpr int kMaxHops = 40;  // Linux's own limit (ELOOP)
  std::error_code ec;
  fs::path p = path;
  for (int hops = 0; fs::is_symlink(p, ec); ++hops) {
    const fs::path next = fs::read_symlink(p, ec);
    if (ec || hops == kMaxHops) {
      return MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: its symlinks do not end in a file",
                                                       path.string()));
    }
    p = next.is_absolute() ? next : p.parent_path() / next;
  }
  return p;
}

bool CanCreateFilesIn(const fs::path& folder) {
  for (int attempt = 0; attempt < 4; ++attempt) {  // a probe left by a killed run of the same pid: the next name
    const fs::path probe = Beside(folder / "vid2rig-probe", "probe");
    RemovedOnSignal on_signal;
    on_signal.Add(probe);
    const int fd = open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0 && errno == EEXIST) continue;
    if (fd < 0) return false;
    close(fd);
    unlink(probe.c_str());
    return true;
  }
  return false;
}

bool SameFile(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::equivalent(a, b, ec)) return true;
  const auto resolved = [](const fs::path& p) {
    std::error_code error;
    const fs::path canonical = fs::weakly_canonical(p, error);
    return error ? fs::absolute(p, error).lexically_normal() : canonical;
  };
  return resolved(a) == resolved(b);
}

Status WriteAtomically(std::span<const fs::path> paths,
                       const std::function<Status(std::span<const fs::path> temporaries)>& write) {
  std::error_code ec;
  std::vector<fs::path> targets;
  for (size_t i = 0; i < paths.size(); ++i) {
    Expected<fs::path> target = WrittenPath(paths[i]);
    if (!target) return std::unexpected(target.error());
    targets.push_back(*target);
    if (auto status = CheckTarget(targets[i]); !status) return status;
    for (size_t k = 0; k < i; ++k) {
      if (SameFile(targets[i], targets[k])) {  // two links to one file not written yet, too
        return MakeError(ErrorKind::kUsage, fmt::format("{} is given as two different outputs", paths[i].string()));
      }
    }
  }
  // Declared before `pending`, so that signals stay held until its paths are released: a signal held back
  // during the commit must not then remove a backup kept as the only copy of an old file.
  std::optional<SignalsHeld> held;
  std::vector<fs::path> temporaries;
  RemovedOnSignal pending;  // a Ctrl-C from here on removes them
  for (const fs::path& target : targets) {
    temporaries.push_back(Beside(target, "tmp"));
    pending.Add(temporaries.back());
    // While it is written the temporary is the owner's alone (a private take is never readable by others,
    // even half-written); the commit gives it the old file's permissions. Owner-writable, so that the writer
    // can truncate it even when the old file is read-only (0444).
    if (fs::is_regular_file(target, ec)) {
      const int fd = open(temporaries.back().c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
      if (fd >= 0) {
        fchmod(fd, S_IRUSR | S_IWUSR);  // past the umask, which could only take bits away
        close(fd);
      }
    }
  }
  const auto remove_all = [&](const std::vector<fs::path>& files) {
    for (const fs::path& file : files) fs::remove(file, ec);
  };
  Status status;
  try {
    status = write(temporaries);
  } catch (...) {
    remove_all(temporaries);
    throw;
  }
  if (!status) {
    remove_all(temporaries);
    return status;
  }
  // Commit: the old files are kept as hard links until every rename has succeeded. Ctrl-C waits for it
  // (microseconds), so that it cannot leave some outputs replaced and some not.
  held.emplace();
  std::vector<fs::path> backups(paths.size());
  std::vector<bool> existed(paths.size(), false);
  for (size_t i = 0; i < paths.size() && status; ++i) {
    existed[i] = fs::exists(targets[i], ec);
    if (existed[i]) {
      // Again, for a writer that replaced the temporary rather than writing into it.
      fs::permissions(temporaries[i], fs::status(targets[i], ec).permissions(), ec);
      backups[i] = Beside(targets[i], "old");
      pending.Add(backups[i]);
      fs::create_hard_link(targets[i], backups[i], ec);
      if (ec) backups[i].clear();  // no hard links here: this one cannot be restored
    }
    fs::rename(temporaries[i], targets[i], ec);
    if (ec) {
      status = MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: {}", paths[i].string(), ec.message()));
      for (size_t k = 0; k < i; ++k) {  // undo the renames before this one
        if (!backups[k].empty()) {
          fs::rename(backups[k], targets[k], ec);
          if (ec) {  // the backup is now the only copy of the old file: keep it, and say where
            status = MakeError(ErrorKind::kOutput, fmt::format("cannot write {}; the old {} is kept as {}",
                                                               paths[i].string(), paths[k].string(), backups[k].string()));
            backups[k].clear();
          }
        } else if (!existed[k]) {
          fs::remove(targets[k], ec);
        }  // else its old contents are gone (no hard link): the new file is better than none
      }
      remove_all(std::vector<fs::path>(temporaries.begin() + i, temporaries.end()));
    }
  }
  remove_all(backups);
  return status;
}

Status WriteAtomically(const fs::path& path, const std::function<Status(const fs::path& temporary)>& write) {
  return WriteAtomically(std::span<const fs::path>(&path, 1),
                         [&](std::span<const fs::path> temporaries) { return write(temporaries[0]); });
}

}  // namespace vid2rig
