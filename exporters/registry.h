// exporters/registry.h — the one explicit table of file formats (Assimp's exporter table, minus
// self-registration): each entry is {id, extension, description, flag, function(s)}, a writer for the
// exporters and a reader and a validator for the importers. Adding a format is one row in registry.cc
// plus its writer or reader; convert, validate and --help find it there.
#pragma once

#include <filesystem>
#include <istream>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "exporters/export_options.h"
#include "skeleton/animation.h"

namespace vid2rig {

using WriteFn = Status (*)(const Take& take, const ExportOptions& options, std::ostream& out);
using ReadFn = Expected<Take> (*)(std::istream& in, const ImportOptions& options);
// `vid2rig validate`: one line per defect, empty when clean; options.base_directory is the file's folder.
using ValidateFn = std::vector<std::string> (*)(std::istream& in, const ImportOptions& options);

struct ExporterEntry {
  std::string_view id;           // "bvh"
  std::string_view extension;    // ".bvh", lower case, with the dot
  std::string_view description;  // one line for --help
  bool experimental;             // shown as such in --help and docs
  WriteFn write;
};

struct ImporterEntry {
  std::string_view id;
  std::string_view extension;
  std::string_view description;
  bool file_units_unknown;  // BVH has no units nor up axis: guess them (glTF is metres, Y up by spec)
  ReadFn read;
  ValidateFn validate;
};

std::span<const ExporterEntry> Exporters();
std::span<const ImporterEntry> Importers();

// A path's extension in lower case, with its dot (".bvh"; "" for none): how every command compares them.
std::string LowerCaseExtension(const std::filesystem::path& path);

// Lookups; nullptr when nothing matches. Extensions match case-insensitively, with or without the dot.
const ExporterEntry* FindExporter(std::string_view id);
const ExporterEntry* FindExporterByExtension(std::string_view extension);
const ImporterEntry* FindImporterByExtension(std::string_view extension);

// One file to write: its format's entry and its path.
struct ExportTarget {
  const ExporterEntry* exporter = nullptr;
  std::filesystem::path path;
};

// Writes every target through a temporary file beside it, and renames them over their paths only when
// every writer succeeded (WriteAtomically): one failure (Blender's, a full disk) leaves no partial file
// and every older file of those names as it was, not a half-replaced set. An error names its file
// ("PATH: ..."). Needs a non-null exporter in every target.
Status ExportFiles(std::span<const ExportTarget> targets, const Take& take, const ExportOptions& options);

// One file (ExportFiles of one target).
Status ExportFile(const ExporterEntry& exporter, const Take& take, const ExportOptions& options,
                  const std::filesystem::path& path);

// Whether `path` is a file vid2rig can read: else the one-line error ("PATH: no such file", "is a folder",
// "cannot be opened for reading", "file is empty"), the same for every command.
Status CheckInputFile(const std::filesystem::path& path);

// Reads a file by its extension, then brings it to the contract's metres and Y up (NormalizeUnits). `note`,
// when given, gets what was guessed about a file without units or axes (BVH), for the user; else empty.
Expected<Take> ImportFile(const std::filesystem::path& path, const ImportOptions& options, std::string* note = nullptr);

}  // namespace vid2rig
