# The command cycle and the drive behaviours.
rover_add_test(NAME behaviors_test
  SOURCES command_factory_test.cc command_executor_test.cc drive_behaviors_test.cc safety_monitor_test.cc stereo_target_tracker_test.cc
  LIBS rover_behaviors rover_sim test_support)
# goto and roam on fake hardware (the blank camera needs the deploy folder's calibration).
rover_add_test(NAME navigation_behaviors_test
  SOURCES navigation_behaviors_test.cc
  LIBS rover_behaviors test_support)
target_compile_definitions(navigation_behaviors_test PRIVATE ROVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# The executive (fig. 3.31's cycle) on the simulated rover with its arm.
rover_add_test(NAME executive_test
  SOURCES executive_test.cc
  LIBS rover_behaviors rover_sim test_support)
