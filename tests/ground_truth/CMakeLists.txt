rover_add_test(NAME sky_ground_truth_test SOURCES sky_ground_truth_test.cc
               LIBS rover_ground_truth rover_sim_cameras common_options)
