# The simulated yard's physics: drive slip and collisions, MicroArm-I kinematics, the arm's
# sensors, soil, sample cache and instrument tray.
rover_add_test(NAME micro_arm_kinematics_test SOURCES micro_arm_kinematics_test.cc
               LIBS common_kinematics)
