#include "exporters/validator.h"

#include <fstream>
#include <string>

#include <fmt/format.h>

#include "exporters/registry.h"

namespace vid2rig {

Expected<std::vector<std::string>> ValidateFile(const std::filesystem::path& path) {
  if (auto status = CheckInputFile(path); !status) return std::unexpected(status.error());
  const ImporterEntry* format = FindImporterByExtension(path.extension().string());
  if (!format) {
    std::string known;
    for (const ImporterEntry& entry : Importers()) known += fmt::format("{}{}", known.empty() ? "" : ", ", entry.extension);
    return MakeError(ErrorKind::kUsage, fmt::format("{}: cannot validate '{}' files ({})", path.string(),
                                                    path.extension().string(), known));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorKind::kInput, fmt::format("{}: cannot be opened for reading", path.string()));
  ImportOptions options;
  options.base_directory = path.parent_path().string();  // a .gltf's external buffers sit beside it
  return format->validate(in, options);
}

}  // namespace vid2rig
