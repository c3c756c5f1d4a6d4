// exporters/process.h — running an external tool (Blender) without a shell, for the FBX writer.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "skeleton/status.h"

namespace vid2rig {

// Runs argv[0] (searched on PATH when it has no '/') with the arguments, its stdout and stderr going to
// `log_path`, and waits for it. Returns its exit status (or an error when it could not be started).
// `environment` ("NAME=value" entries) replaces the caller's when given.
Expected<int> RunProcess(const std::vector<std::string>& argv, const std::filesystem::path& log_path,
                         const std::vector<std::string>* environment = nullptr);

// The caller's environment without what redirects an embedded Python (PYTHONHOME, PYTHONPATH,
// VIRTUAL_ENV) and without pyenv/virtualenv folders on PATH: Debian's Blender picks its Python modules
// (numpy) from the first python3 on PATH, and a pyenv one lacks them.
std::vector<std::string> EnvironmentForSystemPython();

// The executable's full path if `name` is on PATH (or is itself an executable path), else empty.
std::string FindOnPath(const std::string& name);

// The last non-empty line of a text file that looks like an error, else its last non-empty line.
std::string LastErrorLine(const std::filesystem::path& path);

}  // namespace vid2rig
