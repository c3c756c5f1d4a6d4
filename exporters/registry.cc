#include "exporters/registry.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "exporters/atomic_file.h"
#include "exporters/bvh.h"
#include "exporters/fbx.h"
#include "exporters/gltf.h"
#include "exporters/joints_json.h"
#include "exporters/units.h"

namespace vid2rig {

std::span<const ExporterEntry> Exporters() {
  static const ExporterEntry kTable[] = {
      {"bvh", ".bvh", "Biovision Hierarchy: rest pose in the OFFSETs (T-pose for the body model), Y up, metres", false, &WriteBvh},
      {"glb", ".glb", "glTF 2.0 binary: skinned body mesh, skin and one animation", false, &WriteGlb},
      {"gltf", ".gltf", "glTF 2.0 JSON with the buffer embedded", false, &WriteGltf},
      {"fbx", ".fbx", "FBX 7.4 binary, written by Blender's own exporter (needs Blender)", false, &WriteFbx},
      {"joints", ".json", "vid2rig joints file: per-frame image and world joint positions", false,
       &WriteJointsJson},
  };
  return kTable;
}

std::span<const ImporterEntry> Importers() {
  // Overloaded validators: the table takes their stream form.
  static const ImporterEntry kTable[] = {
      {"bvh", ".bvh", "Biovision Hierarchy (units and up axis guessed, see docs/formats.md)", true, &ReadBvh,
       &ValidateBvh},
      {"glb", ".glb", "glTF 2.0 binary: first skin and first animation", false, &ReadGltf,
       static_cast<ValidateFn>(&ValidateGltf)},
      {"gltf", ".gltf", "glTF 2.0 JSON: first skin and first animation", false, &ReadGltf,
       static_cast<ValidateFn>(&ValidateGltf)},
      {"fbx", ".fbx", "FBX, read with Assimp: the skin's bones and the first animation, in the file's units and axes", false,
       &ReadFbx, static_cast<ValidateFn>(&ValidateFbx)},
      {"joints", ".json", "vid2rig joints file of the 16-joint body model", false, &ReadJointsJson, &ValidateJointsJson},
  };
  return kTable;
}

namespace {

// ".EXT" or "EXT" as ".ext".
std::string NormalizedExtension(std::string_view extension) {
  std::string e(extension);
  if (e.empty() || e[0] != '.') e.insert(e.begin(), '.');
  return LowerCaseExtension(std::filesystem::path("x" + e));
}

template <typename Entry>
const Entry* FindBy(std::span<const Entry> table, std::string_view Entry::*field, std::string_view key) {
  for (const Entry& entry : table) {
    if (entry.*field == key) return &entry;
  }
  return nullptr;
}

}  // namespace

std::string LowerCaseExtension(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
  return extension;
}

const ExporterEntry* FindExporter(std::string_view id) { return FindBy(Exporters(), &ExporterEntry::id, id); }

const ExporterEntry* FindExporterByExtension(std::string_view extension) {
  return FindBy(Exporters(), &ExporterEntry::extension, NormalizedExtension(extension));
}

const ImporterEntry* FindImporterByExtension(std::string_view extension) {
  return FindBy(Importers(), &ImporterEntry::extension, NormalizedExtension(extension));
}

Status ExportFiles(std::span<const ExportTarget> targets, const Take& take, const ExportOptions& options) {
  std::vector<std::filesystem::path> paths;
  for (const ExportTarget& target : targets) paths.push_back(target.path);
  return WriteAtomically(paths, [&](std::span<const std::filesystem::path> temporaries) -> Status {
    for (size_t i = 0; i < targets.size(); ++i) {
      const std::filesystem::path& path = targets[i].path;
      std::ofstream out(temporaries[i], std::ios::binary | std::ios::trunc);
      Status status;
      if (!out) {
        status = MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: folder {} is not writable", path.string(),
                                                           temporaries[i].parent_path().string()));
      } else {
        status = targets[i].exporter->write(take, options, out);
        out.close();  // the last buffered bytes reach the disk here, and can fail here
        if (status && !out) {
          status = MakeError(ErrorKind::kOutput, fmt::format("cannot write {}: disk full or I/O error", path.string()));
        }
      }
      if (!status) return std::unexpected(WithContext(status.error(), path.string() + ": "));
    }
    return {};
  });
}

Status ExportFile(const ExporterEntry& exporter, const Take& take, const ExportOptions& options,
                  const std::filesystem::path& path) {
  const ExportTarget target{&exporter, path};
  return ExportFiles(std::span(&target, 1), take, options);
}

Status CheckInputFile(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) return MakeError(ErrorKind::kInput, fmt::format("{}: no such file", path.string()));
  if (fs::is_directory(path, ec)) return MakeError(ErrorKind::kInput, fmt::format("{}: is a folder", path.string()));
  if (!std::ifstream(path, std::ios::binary)) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: cannot be opened for reading", path.string()));
  }
  if (fs::file_size(path, ec) == 0) return MakeError(ErrorKind::kInput, fmt::format("{}: file is empty", path.string()));
  return {};
}

Expected<Take> ImportFile(const std::filesystem::path& path, const ImportOptions& options, std::string* note) {
  if (note) note->clear();
  namespace fs = std::filesystem;
  const ImporterEntry* importer = FindImporterByExtension(path.extension().string());
  if (!importer) {
    return MakeError(ErrorKind::kInput, fmt::format("{}: unknown input format '{}'", path.string(),
                                                    path.extension().string()));
  }
  if (auto status = CheckInputFile(path); !status) return std::unexpected(status.error());
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(ErrorKind::kInput, fmt::format("{}: cannot be opened for reading", path.string()));
  ImportOptions local = options;
  if (local.base_directory.empty()) local.base_directory = path.parent_path().string();
  Expected<Take> take = importer->read(in, local);
  if (!take) return std::unexpected(WithContext(take.error(), path.filename().string() + ": "));
  if (importer->file_units_unknown) {
    if (auto status = NormalizeUnits(local, &*take, note); !status) {
      return std::unexpected(WithContext(status.error(), path.filename().string() + ": "));
    }
  }
  return take;
}

}  // namespace vid2rig
