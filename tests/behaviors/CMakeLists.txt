# The command cycle and the drive behaviours.
rover_add_test(NAME behaviors_test
  SOURCES command_factory_test.cc command_executor_test.cc drive_behaviors_test.cc safety_monitor_test.cc stereo_target_tracker_test.cc
  LIBS rover_behaviors rover_sim test_support)
