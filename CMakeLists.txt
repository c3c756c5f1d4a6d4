cmake_minimum_required(VERSION 3.25)
project(vid2rig VERSION 0.1.0 LANGUAGES CXX)

# C++23 as g++ 12 has it: std::expected yes, std::format no (fmt instead).
set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VID2RIG_BUILD_TESTS "Build the unit and integration tests" ON)
option(VID2RIG_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(VID2RIG_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(VID2RIG_FUZZ "Build the libFuzzer targets in tests/fuzz (clang >= 16 only)" OFF)

# Sanitizers: any report aborts the process, so a ctest run fails on the first one.
set(vid2rig_sanitize_flags -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
if(VID2RIG_SANITIZE AND NOT VID2RIG_FUZZ)
  add_compile_options(${vid2rig_sanitize_flags})
  add_link_options(${vid2rig_sanitize_flags})
endif()
# Fuzzing: every library gets coverage instrumentation (fuzzer-no-link) plus ASan/UBSan; only the fuzz
# targets link the libFuzzer main. clang 14 (Debian's default) cannot compile libstdc++ 12's
# std::expected (no conditionally trivial destructors, P0848); clang 16 can, but like every clang before
# 19 it reports __cpp_concepts 201907, which hides <expected>. Only <expected> tests for 202002.
if(VID2RIG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR CMAKE_CXX_COMPILER_VERSION VERSION_LESS 16)
    message(FATAL_ERROR "VID2RIG_FUZZ needs clang++ >= 16 (Debian: clang-16 libclang-rt-16-dev), "
                        "e.g. CXX=clang++-16; this is ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
  endif()
  if(CMAKE_CXX_COMPILER_VERSION VERSION_LESS 19)
    add_compile_options(-U__cpp_concepts -D__cpp_concepts=202002L)
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link ${vid2rig_sanitize_flags})
  add_link_options(${vid2rig_sanitize_flags})
endif()

# Every dependency is a Debian package found through its CMake config; nothing is vendored or downloaded.
find_package(glm REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(assimp REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc videoio video objdetect imgcodecs)

add_compile_options(-Wall -Wextra -Wpedantic)

if(VID2RIG_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# vid2rig_add_test(NAME SOURCES... LIBS ...): one GoogleTest binary registered with ctest.
function(vid2rig_add_test name)
  if(NOT VID2RIG_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} fmt::fmt GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    VID2RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VID2RIG_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

add_subdirectory(skeleton)
add_subdirectory(exporters)
add_subdirectory(converter)
if(VID2RIG_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(VID2RIG_BUILD_BENCHMARKS)
  add_subdirectory(tests/bench)
endif()
