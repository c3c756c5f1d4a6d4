// tests/fuzz/fuzz_check.h — what every fuzz target asserts beyond "no sanitizer report": a take that a
// reader accepts is valid, every writer takes it, and what the writers produce passes our own validators.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "exporters/bvh.h"
#include "exporters/export_options.h"
#include "exporters/gltf.h"
#include "exporters/joints_json.h"
#include "skeleton/animation.h"

namespace vid2rig::fuzz {

// Aborts, so libFuzzer saves the input as a crash and the replay binary fails.
[[noreturn]] inline void Fail(std::string_view what, std::string_view detail) {
  std::fprintf(stderr, "fuzz check failed: %.*s: %.*s\n", static_cast<int>(what.size()), what.data(),
               static_cast<int>(detail.size()), detail.data());
  std::abort();
}

// Readers must not reach the file system on behalf of a fuzzed file (a .gltf's external buffer URIs).
inline ImportOptions FuzzImportOptions() {
  ImportOptions options;
  options.base_directory = "/nonexistent/vid2rig-fuzz";
  return options;
}

// Runs every writer (an uncaught exception in one is a crash of its own), then fails with all defects.
inline void CheckWritable(const Take& take) {
  if (Status valid = take.Validate(); !valid) Fail("reader returned an invalid take", valid.error().message);
  const ExportOptions options;
  std::string defects;
  const auto add = [&](std::string_view what, const std::string& detail) {
    defects += fmt::format("{}{}: {}", defects.empty() ? "" : "; ", what, detail);
  };
  {
    std::stringstream bvh;
    if (Status s = WriteBvh(take, options, bvh); !s) {
      add("WriteBvh refused a read take", s.error().message);
    } else if (std::vector<std::string> found = ValidateBvh(bvh); !found.empty()) {
      add("written BVH invalid", found[0]);
    }
  }
  {
    std::stringstream glb;
    if (Status s = WriteGlb(take, options, glb); !s) {
      add("WriteGlb refused a read take", s.error().message);
    } else {
      const std::string bytes = glb.str();
      const std::vector<std::string> found =
          ValidateGltf(std::span(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
      if (!found.empty()) add("written GLB invalid", found[0]);
    }
  }
  {
    std::stringstream joints;
    if (Status s = WriteJointsJson(take, options, joints); !s) add("WriteJointsJson refused a read take", s.error().message);
  }
  if (!defects.empty()) Fail("a take the reader accepted", defects);
}

}  // namespace vid2rig::fuzz
