// exporters/atomic_file.h — writing files so that a failure never leaves a partial file nor destroys the
// ones already there (every output of vid2rig goes through it).
#pragma once

#include <filesystem>
#include <functional>
#include <span>

#include "skeleton/status.h"

namespace vid2rig {

// Calls `write` with one temporary path per entry of `paths` (same order) and renames the temporaries over
// `paths` only when `write` succeeded; otherwise they are removed and `paths` are untouched. Should a rename
// fail, the files already replaced get their old contents back (kept as hard links until then; on a file
// system without hard links an old file cannot be put back), so the set is all new or all as it was. A
// temporary is in its target's folder (so the rename is atomic, on one file system) and ends with the same
// extension (for writers that pick the format by it, like OpenCV's): ".NAME.PID-N.tmp.EXT". Fails without
// calling `write` when a folder does not exist, a path is a folder, or two paths name the same file. A path
// that is a symlink is written through to its target (the link stays), and a replaced file keeps its
// permissions. An
// exception from `write` removes the temporaries and propagates. So does a signal (Ctrl-C), once
// RemoveTemporariesOnSignal (signal_cleanup.h) is on.
Status WriteAtomically(std::span<const std::filesystem::path> paths,
                       const std::function<Status(std::span<const std::filesystem::path> temporaries)>& write);

// Whether a new file can be made in `folder` (it is tried: a hidden probe, created and removed), which
// permissions, a read-only mount or a pseudo file system (/proc) refuse. A caller can then refuse an output
// before a long conversion rather than after it.
bool CanCreateFilesIn(const std::filesystem::path& folder);

// Where a write to `path` lands: a symlink's final target (written through, as cp and editors do, so the
// link stays a link and its target gets the new contents), else `path` itself. A loop of links is an error
// (ErrorKind::kOutput). Callers that check outputs early check this path.
Expected<std::filesystem::path> WrittenPath(const std::filesystem::path& path);

// Whether two paths name one file: the same file on disk (hard links too) or, for paths that do not exist
// yet, the same absolute path once ".", ".." and symlinks of existing folders are resolved.
bool SameFile(const std::filesystem::path& a, const std::filesystem::path& b);

// One file.
Status WriteAtomically(const std::filesystem::path& path,
                       const std::function<Status(const std::filesystem::path& temporary)>& write);

}  // namespace vid2rig
