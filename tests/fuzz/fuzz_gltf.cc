// tests/fuzz/fuzz_gltf.cc — libFuzzer target: ValidateGltf and ReadGltf on arbitrary .gltf/.glb bytes;
// an accepted take must be writable.
#include <cstddef>
#include <cstdint>
#include <span>
#include <sstream>
#include <string>

#include "exporters/gltf.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace vid2rig;
  (void)ValidateGltf(std::span(data, size));
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  Expected<Take> take = ReadGltf(in, fuzz::FuzzImportOptions());
  if (take) fuzz::CheckWritable(*take);
  return 0;
}
