rover_add_test(NAME server_unit_test
  SOURCES authority_test.cc options_validation_test.cc
  LIBS rover_server_core rover_behaviors rover_sim test_support)
target_compile_definitions(server_unit_test PRIVATE ROVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
