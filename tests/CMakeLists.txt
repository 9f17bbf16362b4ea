# Tests mirror the source tree: tests/X holds the tests of common/X, rover_server/X or
# ground_station/X (tests/common for all of common/); integration tests run a loopback server,
# GUI tests run under Xvfb; support/ holds the shared helpers. Each folder adds its own
# executables through rover_add_test().
include(GoogleTest)

# Under ROVER_SANITIZE every test runs with the checked-in leak suppressions (Qt, VTK and Mesa
# keep allocations until exit; the file says which and why). One variable only: a list would not
# survive gtest_discover_tests' PROPERTIES.
set(ROVER_TEST_ENVIRONMENT "")
if(ROVER_SANITIZE)
  set(ROVER_TEST_ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_SOURCE_DIR}/deploy/sanitizers/lsan.supp:print_suppressions=0")
endif()

# rover_add_test(NAME name SOURCES a.cc ... LIBS lib ... [LABELS l ...])
function(rover_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  set_target_properties(${T_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set(properties TIMEOUT 300)
  if(ROVER_TEST_ENVIRONMENT)
    list(APPEND properties ENVIRONMENT "${ROVER_TEST_ENVIRONMENT}")
  endif()
  if(T_LABELS)
    list(APPEND properties LABELS "${T_LABELS}")
  endif()
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES ${properties})
endfunction()

add_subdirectory(support)
add_subdirectory(common)
add_subdirectory(perception)
add_subdirectory(estimation)
add_subdirectory(planning)
add_subdirectory(calibration)
add_subdirectory(ground_truth)
add_subdirectory(behaviors)
add_subdirectory(server)
add_subdirectory(cli)
add_subdirectory(archive)
add_subdirectory(integration)
add_subdirectory(sim)
add_subdirectory(manipulation)
add_subdirectory(lab)
add_subdirectory(segmentation)
add_subdirectory(fuzz)
if(ROVER_BUILD_GUI)
  add_subdirectory(gui)
endif()
