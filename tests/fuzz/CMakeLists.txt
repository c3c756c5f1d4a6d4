# Fuzz targets for the readers. Each target is one LLVMFuzzerTestOneInput source, built two ways:
#  - fuzz_replay_<name>: the target plus replay_main.cc, any compiler (g++ in build/ and build-asan/).
#    ctest `fuzz_regression_<name>` (label `fuzz`) replays tests/data/fuzz/<name>/, the inputs that once
#    crashed, so a fixed bug stays fixed; under the asan preset every sanitizer report fails it.
#  - fuzz_<name>: the libFuzzer binary, only with -DVID2RIG_FUZZ=ON (clang >= 16; see the top level).
#    scripts/sanitize-and-fuzz.sh builds and runs them.
set(vid2rig_fuzz_targets bvh gltf joints_json)
set(vid2rig_fuzz_data "${PROJECT_SOURCE_DIR}/tests/data/fuzz")

foreach(name IN LISTS vid2rig_fuzz_targets)
  add_executable(fuzz_replay_${name} fuzz_${name}.cc replay_main.cc)
  target_link_libraries(fuzz_replay_${name} PRIVATE vid2rig::exporters fmt::fmt)
  add_test(NAME fuzz_regression_${name}
    COMMAND fuzz_replay_${name} "${vid2rig_fuzz_data}/${name}")
  set_tests_properties(fuzz_regression_${name} PROPERTIES LABELS fuzz TIMEOUT 300)

  if(VID2RIG_FUZZ)
    add_executable(fuzz_${name} fuzz_${name}.cc)
    target_link_libraries(fuzz_${name} PRIVATE vid2rig::exporters fmt::fmt)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()

# The replay binary itself works: a real file goes through reader, writers and validators cleanly.
add_test(NAME fuzz_replay_sample_bvh
  COMMAND fuzz_replay_bvh "${PROJECT_SOURCE_DIR}/samples/cmu_05_01.bvh")
set_tests_properties(fuzz_replay_sample_bvh PROPERTIES LABELS fuzz TIMEOUT 300
  PASS_REGULAR_EXPRESSION "replayed 1 inputs, 0 failing")
