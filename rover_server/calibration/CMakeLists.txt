# Camera calibration (thesis 4.1-4.2): target detection and the robust stereo procedure behind
# `rover_lab calibrate`. A tool library: nothing of the server, the GUI or the simulator.
add_library(rover_calibration calibration_pattern.cc stereo_calibration.cc)
target_link_libraries(rover_calibration PUBLIC common_camera common_status rover_proto opencv_core
                      PRIVATE rover_perception opencv_calib3d opencv_features2d opencv_imgproc opencv_imgcodecs)
