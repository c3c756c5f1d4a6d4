# Google Benchmark of the per-frame stages (docs/performance.md). Built with VID2RIG_BUILD_BENCHMARKS,
# not run by ctest: timings belong in reports, not in pass/fail tests. Without Debian's libbenchmark-dev
# (scripts/install-deps.sh installs it) the benchmarks are left out rather than failing the build.
find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(WARNING "Google Benchmark not found (Debian: libbenchmark-dev): vid2rig_benchmarks is not built")
  return()
endif()
add_executable(vid2rig_benchmarks stage_benchmarks.cc)
target_link_libraries(vid2rig_benchmarks PRIVATE vid2rig::converter vid2rig::exporters vid2rig::skeleton
                      benchmark::benchmark)
