#include "exporters/validator.h"

#include <algorithm>
#include <fstream>
#include <iterator>

#include <fmt/format.h>

#include "exporters/bvh.h"
#include "exporters/fbx.h"
#include "exporters/gltf.h"
#include "exporters/joints_json.h"
#include "exporters/registry.h"

namespace vid2rig {

Expected<std::vector<std::string>> ValidateFile(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
  if (auto status = CheckInputFile(path); !status) return std::unexpected(status.error());
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorKind::kInput, fmt::format("{}: cannot be opened for reading", path.string()));
  if (extension == ".bvh") return ValidateBvh(in);
  if (extension == ".json") return ValidateJointsJson(in);
  if (extension == ".gltf" || extension == ".glb" || extension == ".fbx") {
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return extension == ".fbx" ? ValidateFbx(bytes) : ValidateGltf(bytes);
  }
  return MakeError(ErrorKind::kUsage,
                   fmt::format("{}: cannot validate '{}' files (.bvh, .gltf, .glb, .fbx, .json)", path.string(), extension));
}

}  // namespace vid2rig
