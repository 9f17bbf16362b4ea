# Console tests under a virtual X display. Not discovered at build time (that would need a display
# while building); each binary is one ctest entry run through xvfb-run, with gui_test_main.cc's main.
find_program(XVFB_RUN xvfb-run REQUIRED)
function(rover_add_gui_test name timeout_s)
  add_executable(${name}_test ${name}_test.cc gui_test_main.cc)
  target_link_libraries(${name}_test PRIVATE ground_gui test_support GTest::gtest)
  set_target_properties(${name}_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_compile_definitions(${name}_test PRIVATE ROVER_SCREENSHOT_DIR="${CMAKE_BINARY_DIR}/tests/screenshots")
  add_test(NAME gui.${name}
           COMMAND ${XVFB_RUN} -a -s "-screen 0 1600x1200x24" $<TARGET_FILE:${name}_test>)
  set_tests_properties(gui.${name} PROPERTIES LABELS gui TIMEOUT ${timeout_s} ENVIRONMENT "${ROVER_TEST_ENVIRONMENT}")
endfunction()

rover_add_gui_test(ground_station 180)
rover_add_gui_test(estimation_view 180)
rover_add_gui_test(segmentation_view 240)
rover_add_gui_test(navigation_view 300)
rover_add_gui_test(executive_panel 240)
