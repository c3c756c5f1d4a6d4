# converter: the vision pipeline (skeleton + OpenCV) and the vid2rig program.
# One library; each stage is a file pair with its own test file, grouped into a few test binaries so
# one stage's tests build and run without the others'.
add_library(vid2rig_converter
  cli_support.cc
  contour.cc
  convert_command.cc
  eval.cc
  eval_command.cc
  facing.cc
  first_frame_joints.cc
  hand_colour.cc
  lift.cc
  segmentation.cc
  sign_solver.cc
  smoothing.cc
  synth.cc
  synth_command.cc
  tracker.cc
  video_pipeline.cc
  video_source.cc)
add_library(vid2rig::converter ALIAS vid2rig_converter)
target_include_directories(vid2rig_converter PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vid2rig_converter
  PUBLIC vid2rig::skeleton vid2rig::exporters ${OpenCV_LIBS} CLI11::CLI11
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt)
# Where OpenCV's Haar cascades live (Debian opencv-data), for the facing cue.
target_compile_definitions(vid2rig_converter PRIVATE VID2RIG_OPENCV_DATA_DIR="/usr/share/opencv4")

add_executable(vid2rig main.cc)
target_link_libraries(vid2rig PRIVATE vid2rig::converter)

vid2rig_add_test(converter_test
  SOURCES convert_command_test.cc video_pipeline_test.cc
  LIBS vid2rig::converter vid2rig::exporters)
vid2rig_add_test(converter_frontend_test
  SOURCES contour_test.cc facing_test.cc first_frame_joints_test.cc segmentation_test.cc video_source_test.cc
  LIBS vid2rig::converter)
vid2rig_add_test(converter_tracking_test
  SOURCES hand_colour_test.cc lift_test.cc sign_solver_test.cc smoothing_test.cc tracker_test.cc
  LIBS vid2rig::converter)
vid2rig_add_test(converter_synth_test
  SOURCES eval_test.cc synth_test.cc
  LIBS vid2rig::converter nlohmann_json::nlohmann_json)
vid2rig_add_test(converter_regression_test
  SOURCES regression_test.cc
  LIBS vid2rig::converter vid2rig::exporters)
