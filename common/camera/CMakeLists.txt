# Camera models: OpenCV's pinhole + radial-tangential lens, stereo rigs and their YAML files.
add_library(common_camera camera_model.cc stereo_rig.cc)
target_include_directories(common_camera PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(common_camera PUBLIC common_status Eigen3::Eigen PRIVATE opencv_core)
