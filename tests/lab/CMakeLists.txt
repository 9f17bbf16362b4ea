# rover_lab's commands and evaluations (rover_server/lab).
rover_add_test(NAME calibrate_command_test
               SOURCES calibrate_command_test.cc ${CMAKE_SOURCE_DIR}/rover_server/lab/calibrate_command.cc
               LIBS rover_calibration common_options CLI11::CLI11 opencv_calib3d opencv_imgcodecs opencv_imgproc)
target_compile_definitions(calibrate_command_test PRIVATE ROVER_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data")
rover_add_test(NAME sim_render_command_test
               SOURCES sim_render_command_test.cc ${CMAKE_SOURCE_DIR}/rover_server/lab/sim_render_command.cc
               LIBS rover_lab_args rover_sim_cameras CLI11::CLI11 opencv_imgcodecs opencv_imgproc)
rover_add_test(NAME stereo_eval_test SOURCES stereo_eval_test.cc LIBS rover_lab_eval rover_behaviors common_options)
rover_add_test(NAME eval_stereo_command_test
               SOURCES eval_stereo_command_test.cc ${CMAKE_SOURCE_DIR}/rover_server/lab/eval_stereo_command.cc
               LIBS rover_lab_args rover_lab_eval rover_behaviors common_options rover_proto CLI11::CLI11)
rover_add_test(NAME arm_eval_test SOURCES arm_eval_test.cc LIBS rover_arm_eval)
# The navigation evaluation's A* reference, shard argument and obstructed yards.
rover_add_test(NAME navigation_eval_test SOURCES navigation_eval_test.cc LIBS rover_navigation_eval)
# Thesis 4.6's run, graded: the cache check, the rates, a few steps closed-loop.
rover_add_test(NAME roaming_acquisition_eval_test SOURCES roaming_acquisition_eval_test.cc
               LIBS rover_roaming_acquisition_eval)
