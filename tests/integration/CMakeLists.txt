rover_add_test(NAME server_link_test SOURCES server_link_test.cc bad_input_test.cc
  LIBS test_support LABELS integration)
rover_add_test(NAME arm_commands_test SOURCES arm_commands_test.cc LIBS test_support LABELS integration)
rover_add_test(NAME cli_process_test SOURCES cli_process_test.cc
  LIBS test_support LABELS integration)
# The process tests run the real binaries.
add_dependencies(cli_process_test rover_server rover_cli)

rover_add_test(NAME archive_kill_test SOURCES archive_kill_test.cc
  LIBS test_support rover_archive LABELS integration archive)
add_dependencies(archive_kill_test rover_server)
# The kill loop at the issue's count (100 kills, about 100 s on 2 cores): configure with
# -DROVER_LONG_TESTS=ON, then ctest -L long. The default suite runs 10.
option(ROVER_LONG_TESTS "Register the long-running tests (label long)" OFF)
if(ROVER_LONG_TESTS)
  add_test(NAME archive_kill_loop_100 COMMAND archive_kill_test
           --gtest_filter=ArchiveKillTest.KilledMidMissionLosesNoAckOrEventAnyClientReceived)
  set_tests_properties(archive_kill_loop_100 PROPERTIES ENVIRONMENT ROVER_ARCHIVE_KILLS=100 LABELS "long;archive"
                       TIMEOUT 900)
endif()

rover_add_test(NAME segment_command_test SOURCES segment_command_test.cc LIBS test_support LABELS integration)

# TLS, roles by certificate, refusals and the network hazards (docs/security.md). The refusal loop
# at the issue's 1,000 attempts: -DROVER_LONG_TESTS=ON, then ctest -L long.
rover_add_test(NAME security_test SOURCES security_test.cc LIBS test_support LABELS integration security)
if(ROVER_LONG_TESTS)
  add_test(NAME security_refusals_1000 COMMAND security_test
           --gtest_filter=SecurityTest.RefusedAttemptsNeverGetPastTheHandshakeOrRunACommandAndEachIsLogged)
  set_tests_properties(security_refusals_1000 PROPERTIES ENVIRONMENT ROVER_SECURITY_ATTEMPTS=1000
                       LABELS "long;security" TIMEOUT 900)
endif()
rover_add_test(NAME navigation_commands_test SOURCES navigation_commands_test.cc LIBS test_support LABELS integration)
rover_add_test(NAME safety_link_test SOURCES safety_link_test.cc LIBS test_support LABELS integration)
rover_add_test(NAME autonomy_commands_test SOURCES autonomy_commands_test.cc LIBS test_support LABELS integration)
