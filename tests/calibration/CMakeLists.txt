rover_add_test(NAME sim_stereo_calibration_test SOURCES sim_stereo_calibration_test.cc
               LIBS rover_calibration rover_perception rover_sim_cameras common_options)
