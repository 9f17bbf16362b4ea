# Console tests under a virtual X display. Not discovered at build time (that would need a display
# while building); each binary is one ctest entry run through xvfb-run.
find_program(XVFB_RUN xvfb-run REQUIRED)
add_executable(ground_station_test ground_station_test.cc)
target_link_libraries(ground_station_test PRIVATE ground_gui test_support GTest::gtest)
set_target_properties(ground_station_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_compile_definitions(ground_station_test PRIVATE
  ROVER_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/tests/screenshots")
add_test(NAME gui.ground_station
         COMMAND ${XVFB_RUN} -a -s "-screen 0 1600x1200x24" $<TARGET_FILE:ground_station_test>)
set_tests_properties(gui.ground_station PROPERTIES LABELS gui TIMEOUT 180 ENVIRONMENT "${ROVER_TEST_ENVIRONMENT}")

add_executable(estimation_view_test estimation_view_test.cc)
target_link_libraries(estimation_view_test PRIVATE ground_gui test_support GTest::gtest)
set_target_properties(estimation_view_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_compile_definitions(estimation_view_test PRIVATE
  ROVER_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/tests/screenshots")
add_test(NAME gui.estimation_view
         COMMAND ${XVFB_RUN} -a -s "-screen 0 1600x1200x24" $<TARGET_FILE:estimation_view_test>)
set_tests_properties(gui.estimation_view PROPERTIES LABELS gui TIMEOUT 180 ENVIRONMENT "${ROVER_TEST_ENVIRONMENT}")

add_executable(segmentation_view_test segmentation_view_test.cc)
target_link_libraries(segmentation_view_test PRIVATE ground_gui test_support GTest::gtest)
set_target_properties(segmentation_view_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_compile_definitions(segmentation_view_test PRIVATE
  ROVER_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/tests/screenshots")
add_test(NAME gui.segmentation_view
         COMMAND ${XVFB_RUN} -a -s "-screen 0 1600x1200x24" $<TARGET_FILE:segmentation_view_test>)
set_tests_properties(gui.segmentation_view PROPERTIES LABELS gui TIMEOUT 240 ENVIRONMENT "${ROVER_TEST_ENVIRONMENT}")

add_executable(navigation_view_test navigation_view_test.cc)
target_link_libraries(navigation_view_test PRIVATE ground_gui test_support GTest::gtest)
set_target_properties(navigation_view_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_compile_definitions(navigation_view_test PRIVATE
  ROVER_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/tests/screenshots")
add_test(NAME gui.navigation_view
         COMMAND ${XVFB_RUN} -a -s "-screen 0 1600x1200x24" $<TARGET_FILE:navigation_view_test>)
set_tests_properties(gui.navigation_view PROPERTIES LABELS gui TIMEOUT 300 ENVIRONMENT "${ROVER_TEST_ENVIRONMENT}")
