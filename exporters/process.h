// exporters/process.h — running an external tool (Blender) without a shell. Internal to exporters.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "skeleton/status.h"

namespace vid2rig {

// Runs argv[0] (searched on PATH when it has no '/') with the arguments, its stdout and stderr going to
// `log_path`, and waits for it. Returns its exit status (or an error when it could not be started).
Expected<int> RunProcess(const std::vector<std::string>& argv, const std::filesystem::path& log_path);

// The executable's full path if `name` is on PATH (or is itself an executable path), else empty.
std::string FindOnPath(const std::string& name);

// The last non-empty line of a text file that looks like an error, else its last non-empty line.
std::string LastErrorLine(const std::filesystem::path& path);

}  // namespace vid2rig
