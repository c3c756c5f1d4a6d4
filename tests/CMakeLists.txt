# Integration tests: vid2rig's output read by the real external clients (Khronos glTF-Validator,
# Blender, the assimp CLI) and vid2rig's own command line. Label `integration`; the clients come from
# `scripts/install-deps.sh --test`, and a test whose client is missing fails saying so. Tests that need
# ../shared report SKIPPED (exit 77) when it is absent. Unit tests live beside the code.
find_package(Python3 REQUIRED COMPONENTS Interpreter)

set(VID2RIG_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared")
set(integration_driver "${CMAKE_CURRENT_SOURCE_DIR}/integration/integration.py")

# vid2rig_integration_test(NAME TIMEOUT_S): one function of integration.py, in its own work directory.
function(vid2rig_integration_test name timeout_s)
  add_test(NAME ${name}
    COMMAND Python3::Interpreter "${integration_driver}"
      --vid2rig "$<TARGET_FILE:vid2rig>"
      --source-dir "${PROJECT_SOURCE_DIR}"
      --shared-dir "${VID2RIG_SHARED_DIR}"
      --work-dir "${CMAKE_CURRENT_BINARY_DIR}/work/${name}"
      ${name})
  set_tests_properties(${name} PROPERTIES
    LABELS integration
    TIMEOUT ${timeout_s}
    SKIP_RETURN_CODE 77)
endfunction()

# Timeouts are several times the measured run on 2 cores: the whole suite took 80 s of test time
# (40 s wall with ctest -j2), the FBX and Blender tests the longest at 15-35 s each.
vid2rig_integration_test(khronos_validator_foreign_files 300)
vid2rig_integration_test(blender_bvh_roundtrip 240)
vid2rig_integration_test(blender_glb_import 180)
vid2rig_integration_test(fbx_roundtrip 240)
vid2rig_integration_test(assimp_cli_reads_ours 120)
vid2rig_integration_test(validate_shared_files 180)
vid2rig_integration_test(fbx_without_blender 60)
vid2rig_integration_test(interrupted_fbx_export 120)
vid2rig_integration_test(progress_on_a_terminal 300)
vid2rig_integration_test(cli_refusals 300)
vid2rig_integration_test(truncated_video 300)
vid2rig_integration_test(several_people 900)
vid2rig_integration_test(cli_help 30)

# Fuzz targets and their regression replays (label `fuzz`); the libFuzzer binaries need -DVID2RIG_FUZZ=ON.
option(VID2RIG_BUILD_FUZZ_REPLAY "Build the fuzz replay binaries and their regression tests" ON)
if(VID2RIG_BUILD_FUZZ_REPLAY OR VID2RIG_FUZZ)
  add_subdirectory(fuzz)
endif()
