rover_add_test(NAME server_link_test SOURCES server_link_test.cc bad_input_test.cc
  LIBS test_support LABELS integration)
rover_add_test(NAME arm_commands_test SOURCES arm_commands_test.cc LIBS test_support LABELS integration)
rover_add_test(NAME cli_process_test SOURCES cli_process_test.cc
  LIBS test_support LABELS integration)
# The process tests run the real binaries.
add_dependencies(cli_process_test rover_server rover_cli)
rover_add_test(NAME segment_command_test SOURCES segment_command_test.cc LIBS test_support LABELS integration)
