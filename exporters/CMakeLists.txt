# exporters: writers, readers and validators of rig files. Depends on skeleton; tinygltf, Assimp and
# nlohmann-json stay private (no third-party type appears in a public header).
add_library(vid2rig_exporters
  atomic_file.cc
  signal_cleanup.cc
  body_mesh.cc
  bvh_reader.cc
  bvh_validator.cc
  bvh_writer.cc
  fbx.cc
  fbx_reader.cc
  fbx_validator.cc
  gltf_reader.cc
  gltf_validator.cc
  gltf_writer.cc
  joints_json.cc
  node_tree.cc
  process.cc
  registry.cc
  units.cc
  validator.cc)
add_library(vid2rig::exporters ALIAS vid2rig_exporters)
target_link_libraries(vid2rig_exporters
  PUBLIC vid2rig::skeleton
  PRIVATE TinyGLTF::TinyGLTF assimp::assimp nlohmann_json::nlohmann_json fmt::fmt)

# Blender's half of the FBX exporter ships inside the program, so vid2rig needs no data files at run time.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/blender/glb_to_fbx.py VID2RIG_GLB_TO_FBX_SCRIPT)
configure_file(glb_to_fbx_script.h.in ${CMAKE_CURRENT_BINARY_DIR}/glb_to_fbx_script.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS blender/glb_to_fbx.py)
target_include_directories(vid2rig_exporters PRIVATE ${CMAKE_CURRENT_BINARY_DIR})

vid2rig_add_test(exporters_test
  SOURCES atomic_file_test.cc body_mesh_test.cc bvh_test.cc fbx_test.cc gltf_test.cc joints_json_test.cc node_tree_test.cc
          registry_test.cc signal_cleanup_test.cc units_test.cc validator_test.cc
  LIBS vid2rig::exporters TinyGLTF::TinyGLTF assimp::assimp nlohmann_json::nlohmann_json)
