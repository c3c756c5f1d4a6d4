// tests/fuzz/fuzz_bvh.cc — libFuzzer target: ValidateBvh and ReadBvh (+ NormalizeUnits, as ImportFile
// does) on arbitrary bytes; an accepted take must be writable.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "exporters/bvh.h"
#include "exporters/units.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace vid2rig;
  const std::string text(reinterpret_cast<const char*>(data), size);
  {
    std::istringstream in(text);
    (void)ValidateBvh(in);
  }
  const ImportOptions options = fuzz::FuzzImportOptions();
  std::istringstream in(text);
  Expected<Take> take = ReadBvh(in, options);
  if (!take || !NormalizeUnits(options, &*take)) return 0;
  fuzz::CheckWritable(*take);
  return 0;
}
