rover_add_test(NAME sim_stereo_calibration_test SOURCES sim_stereo_calibration_test.cc
               LIBS rover_calibration rover_perception rover_sim_cameras common_options)
rover_add_test(NAME sky_ground_truth_test SOURCES sky_ground_truth_test.cc
               LIBS rover_ground_truth rover_sim_cameras common_options)
rover_add_test(NAME calibrate_command_test
               SOURCES calibrate_command_test.cc ${CMAKE_SOURCE_DIR}/rover_server/lab/calibrate_command.cc
               LIBS rover_calibration common_options CLI11::CLI11 opencv_calib3d)
target_compile_definitions(calibrate_command_test PRIVATE ROVER_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data")
