# converter: the vision pipeline (skeleton + OpenCV) and the vid2rig program.
add_library(vid2rig_converter
  convert_command.cc)
add_library(vid2rig::converter ALIAS vid2rig_converter)
target_link_libraries(vid2rig_converter
  PUBLIC vid2rig::skeleton vid2rig::exporters
  PRIVATE ${OpenCV_LIBS})

add_executable(vid2rig main.cc)
target_link_libraries(vid2rig PRIVATE vid2rig::converter vid2rig::exporters CLI11::CLI11 fmt::fmt)

vid2rig_add_test(converter_test
  SOURCES convert_command_test.cc
  LIBS vid2rig::converter vid2rig::exporters)
