# The arm controller (homing, hand-eye, tip force) and the sample routines on the simulated arm.
rover_add_test(NAME arm_controller_test SOURCES arm_controller_test.cc
               LIBS rover_manipulation rover_sim common_kinematics)
rover_add_test(NAME routines_test SOURCES routines_test.cc
               LIBS rover_manipulation rover_sim common_kinematics opencv_imgcodecs)
rover_add_test(NAME cache_file_test SOURCES cache_file_test.cc LIBS rover_manipulation)
