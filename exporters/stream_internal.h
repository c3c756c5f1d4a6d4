// exporters/stream_internal.h — the rest of an input stream as bytes, for the readers and validators whose
// parsers (tinygltf, Assimp) take a whole file in memory. Private to exporters.
#pragma once

#include <cstdint>
#include <istream>
#include <iterator>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "skeleton/status.h"

namespace vid2rig {

// `what` names the format in the error ("glTF", "FBX").
inline Expected<std::vector<uint8_t>> ReadStream(std::istream& in, std::string_view what) {
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return MakeError(ErrorKind::kInput, fmt::format("could not read the {} stream", what));
  return bytes;
}

}  // namespace vid2rig
