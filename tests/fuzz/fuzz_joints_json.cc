// tests/fuzz/fuzz_joints_json.cc — libFuzzer target: ValidateJointsJson and ReadJointsJson on arbitrary
// bytes; an accepted take must be writable.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "exporters/joints_json.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace vid2rig;
  const std::string text(reinterpret_cast<const char*>(data), size);
  {
    std::istringstream in(text);
    (void)ValidateJointsJson(in);
  }
  std::istringstream in(text);
  Expected<Take> take = ReadJointsJson(in, fuzz::FuzzImportOptions());
  if (take) fuzz::CheckWritable(*take);
  return 0;
}
