# The simulated yard's physics: drive slip and collisions, MicroArm-I kinematics, the arm's
# sensors, soil, sample cache and instrument tray.
rover_add_test(NAME micro_arm_kinematics_test SOURCES micro_arm_kinematics_test.cc
               LIBS common_kinematics)
rover_add_test(NAME sim_drive_test SOURCES sim_drive_test.cc LIBS rover_sim common_options)
rover_add_test(NAME sim_arm_test SOURCES sim_arm_test.cc LIBS rover_sim opencv_core)
