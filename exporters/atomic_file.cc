#include "exporters/atomic_file.h"

#include <atomic>
#include <system_error>

#include <fmt/format.h>
#include <unistd.h>

namespace vid2rig {

Status WriteAtomically(const std::filesystem::path& path,
                       const std::function<Status(const std::filesystem::path& temporary)>& write) {
  namespace fs = std::filesystem;
  const fs::path directory = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(directory, ec)) {
    return MakeError(ErrorKind::kOutput,
                     fmt::format("cannot write {}: folder {} does not exist", path.string(), directory.string()));
  }
  if (fs::is_directory(path, ec)) {
    return MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: it is a folder", path.string()));
  }
  static std::atomic<int> counter{0};
  const fs::path temporary = directory / fmt::format(".{}.{}-{}.tmp{}", path.filename().string(), getpid(),
                                                     counter++, path.extension().string());
  Status status = write(temporary);
  if (status) {
    fs::rename(temporary, path, ec);
    if (ec) status = MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: {}", path.string(), ec.message()));
  }
  if (!status) fs::remove(temporary, ec);
  return status;
}

}  // namespace vid2rig
