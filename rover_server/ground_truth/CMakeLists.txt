# The sky camera's ground truth (thesis 4.3): floor-mat calibration (the thesis's cubics and a
# finer fit), the rover's cross located by template correlation, overlays. Outside the autonomy.
add_library(rover_ground_truth sky_calibration.cc cross_locator.cc sky_image_source.cc)
target_link_libraries(rover_ground_truth PUBLIC rover_proto rover_hardware common_status common_geometry Eigen3::Eigen opencv_core
                      PRIVATE rover_calibration opencv_imgproc opencv_imgcodecs)
