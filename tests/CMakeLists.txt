# Tests mirror the source tree: unit tests per module, integration tests on a loopback server,
# GUI tests under Xvfb. Each folder adds its own executables through rover_add_test().
include(GoogleTest)

# rover_add_test(NAME name SOURCES a.cc ... LIBS lib ... [LABELS l ...])
function(rover_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  set_target_properties(${T_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABELS}" TIMEOUT 300)
endfunction()

add_subdirectory(common)
add_subdirectory(server)
add_subdirectory(link)
add_subdirectory(integration)
add_subdirectory(sim)
if(ROVER_BUILD_GUI)
  add_subdirectory(gui)
endif()
