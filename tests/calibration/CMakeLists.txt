rover_add_test(NAME sim_stereo_calibration_test SOURCES sim_stereo_calibration_test.cc
               LIBS rover_calibration rover_perception rover_sim_cameras common_options)
rover_add_test(NAME sky_ground_truth_test SOURCES sky_ground_truth_test.cc
               LIBS rover_ground_truth rover_sim_cameras common_options)
