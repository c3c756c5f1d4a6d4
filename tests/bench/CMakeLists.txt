# Google Benchmark of the per-frame stages (docs/performance.md). Built with VID2RIG_BUILD_BENCHMARKS,
# not run by ctest: timings belong in reports, not in pass/fail tests.
find_package(benchmark REQUIRED)
add_executable(vid2rig_benchmarks stage_benchmarks.cc)
target_link_libraries(vid2rig_benchmarks PRIVATE vid2rig::converter vid2rig::exporters vid2rig::skeleton
                      benchmark::benchmark)
