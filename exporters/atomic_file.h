// exporters/atomic_file.h — writing a file so that a failure never leaves a partial file nor destroys the
// one already there (every output of vid2rig goes through it).
#pragma once

#include <filesystem>
#include <functional>

#include "skeleton/status.h"

namespace vid2rig {

// Calls `write` with a temporary path beside `path` and renames the temporary over `path` only when `write`
// succeeded; otherwise the temporary is removed and `path` is untouched. The temporary is in the same folder
// (so the rename is atomic, on one file system) and ends with the same extension (for writers that pick the
// format by it, like OpenCV's video writer): ".NAME.PID-N.tmp.EXT". Fails, without calling `write`, when
// the folder does not exist or `path` is a folder.
Status WriteAtomically(const std::filesystem::path& path,
                       const std::function<Status(const std::filesystem::path& temporary)>& write);

}  // namespace vid2rig
