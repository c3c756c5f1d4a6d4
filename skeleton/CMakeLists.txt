# skeleton: general skeletons and animations, the 16-joint body model, anthropometry, and the
# positions-to-rotations solver. Depends on GLM only in its headers (fmt formats its messages, privately).
add_library(vid2rig_skeleton
  animation.cc
  body_model.cc
  euler.cc
  forward_kinematics.cc
  frames.cc
  positions_to_rotations.cc
  retarget.cc
  skeleton.cc)
add_library(vid2rig::skeleton ALIAS vid2rig_skeleton)
target_include_directories(vid2rig_skeleton PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(vid2rig_skeleton PUBLIC glm::glm PRIVATE fmt::fmt)
target_compile_definitions(vid2rig_skeleton PUBLIC GLM_ENABLE_EXPERIMENTAL)

vid2rig_add_test(skeleton_test
  SOURCES body_model_test.cc euler_test.cc forward_kinematics_test.cc positions_to_rotations_test.cc
          retarget_test.cc
          skeleton_test.cc
  LIBS vid2rig::skeleton)
