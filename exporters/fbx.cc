#include "exporters/fbx.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>
#include <sstream>

#include <fmt/format.h>
#include <unistd.h>

#include "exporters/gltf.h"
#include "exporters/process.h"
#include "exporters/signal_cleanup.h"
#include "glb_to_fbx_script.h"  // generated from exporters/blender/glb_to_fbx.py: kGlbToFbxScript

namespace vid2rig {
namespace fs = std::filesystem;

std::string FindBlender(const ExportOptions& options) {
  if (!options.blender_path.empty()) return FindOnPath(options.blender_path);
  if (const char* env = std::getenv("VID2RIG_BLENDER"); env && *env) return FindOnPath(env);
  return FindOnPath("blender");
}

namespace {

// A private scratch folder that removes itself, and is removed on Ctrl-C with the files `Add` names (a
// Blender export takes seconds, long enough to be interrupted).
struct ScratchDir {
  fs::path path;
  RemovedOnSignal on_signal;
  ScratchDir() {
    std::string pattern = (fs::temp_directory_path() / "vid2rig-fbx-XXXXXX").string();
    if (mkdtemp(pattern.data())) path = pattern, on_signal.Add(path);
  }
  fs::path Add(const char* name) {
    on_signal.Add(path / name);
    return path / name;
  }
  ~ScratchDir() {
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
  }
};

Status WriteText(const fs::path& path, std::string_view text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  return out ? Status{} : MakeError(ErrorKind::kOutput, fmt::format("cannot write {}", path.string()));
}

}  // namespace

Status WriteFbx(const Take& take, const ExportOptions& options, std::ostream& out) {
  const std::string blender = FindBlender(options);
  if (blender.empty() && !options.blender_path.empty()) {
    return MakeError(ErrorKind::kOutput, fmt::format("FBX export: --blender {} is not an executable file (nor a program "
                                                     "on PATH)", options.blender_path));
  }
  if (blender.empty()) {
    return MakeError(ErrorKind::kOutput,
                     "FBX export needs Blender, which was not found: install it with 'apt-get install blender' "
                     "(or set VID2RIG_BLENDER to its path)");
  }
  ScratchDir scratch;
  if (scratch.path.empty()) return MakeError(ErrorKind::kOutput, "FBX export: cannot create a temporary folder");
  const fs::path glb = scratch.Add("take.glb"), fbx = scratch.Add("take.fbx");
  const fs::path script = scratch.Add("glb_to_fbx.py"), log = scratch.Add("blender.log");
  {
    std::ofstream glb_out(glb, std::ios::binary);
    if (auto status = WriteGlb(take, options, glb_out); !status) return status;
    if (!glb_out) return MakeError(ErrorKind::kOutput, "FBX export: cannot write the intermediate GLB");
  }
  if (auto status = WriteText(script, kGlbToFbxScript); !status) return status;
  const std::vector<std::string> environment = EnvironmentForSystemPython();
  Expected<int> exit_code = RunProcess({blender, "--background", "--factory-startup", "--python-exit-code", "1",
                                        "--python", script.string(), "--", glb.string(), fbx.string()},
                                       log, &environment);
  // Blender that cannot be started is an output not written (exit 5), like one that fails.
  if (!exit_code) return MakeError(ErrorKind::kOutput, "FBX export: " + exit_code.error().message);
  std::error_code ec;
  if (*exit_code != 0 || !fs::exists(fbx, ec) || fs::file_size(fbx, ec) == 0) {
    const std::string why = LastErrorLine(log);
    return MakeError(ErrorKind::kOutput, fmt::format("FBX export: Blender failed (exit {}){}", *exit_code,
                                                     why.empty() ? std::string(" and printed nothing") : ": " + why));
  }
  // Copied in chunks with every write checked: `out << in.rdbuf()` sets no error when the disk fills part
  // way through, and a cut FBX would replace the old file.
  std::ifstream in(fbx, std::ios::binary);
  std::vector<char> chunk(1 << 16);
  while (in.read(chunk.data(), static_cast<std::streamsize>(chunk.size())) || in.gcount() > 0) {
    out.write(chunk.data(), in.gcount());
    if (!out) return MakeError(ErrorKind::kOutput, "FBX export: write failed (disk full or I/O error)");
  }
  if (in.bad() || !in.eof()) return MakeError(ErrorKind::kOutput, "FBX export: cannot read back Blender's FBX");
  return {};
}

}  // namespace vid2rig
