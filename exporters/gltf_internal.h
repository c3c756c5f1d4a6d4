// exporters/gltf_internal.h — tinygltf helpers shared by the glTF reader and validator (private: only
// exporters/gltf_*.cc include it, so no tinygltf type leaks into the public headers).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <tiny_gltf.h>

#include "exporters/export_options.h"
#include "skeleton/animation.h"
#include "skeleton/status.h"

namespace vid2rig::gltf_internal {

// Parses a .glb (sniffed by its "glTF" magic) or .gltf byte string; relative URIs resolve in
// `base_directory`. Images are kept as undecoded bytes (Debian's tinygltf may lack a decoder, and we
// never need the pixels). tinygltf's errors and exceptions become one ErrorKind::kInput line.
Expected<tinygltf::Model> LoadModel(std::span<const uint8_t> bytes, const std::string& base_directory);

// Components per element of a TINYGLTF_TYPE_* (SCALAR 1 ... MAT4 16), 0 when unknown.
int ComponentsPerElement(int type);

// Why accessor `index` cannot be read safely (bad indices, element or view out of its buffer, sparse
// parts out of range), or empty when every byte it names exists.
std::string AccessorDefect(const tinygltf::Model& model, int index);

// Every component of accessor `index` as float ([element * components + component]), with normalised
// integers mapped to [0, 1] / [-1, 1] and sparse substitutions applied. Fails (kInput) when
// AccessorDefect() finds one or when the element type does not have `expected_components` components
// (0 accepts any).
Expected<std::vector<float>> ReadFloats(const tinygltf::Model& model, int index, int expected_components = 0);

// Integer components (indices, JOINTS_n) as unsigned values; floats are truncated.
Expected<std::vector<uint32_t>> ReadUints(const tinygltf::Model& model, int index, int expected_components = 0);

// The take of a parsed model (ReadGltf after parsing; ValidateGltf runs it, so that what the reader
// refuses is a defect).
Expected<Take> TakeFromModel(const tinygltf::Model& model, const ImportOptions& options);

}  // namespace vid2rig::gltf_internal
