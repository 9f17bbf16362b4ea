# Google Benchmark binaries, one core, peers measured in the same run. Not run by ctest: run them
# by hand (build/bin/*_bench) and quote medians and ratios.
# rover_add_bench(NAME name SOURCES a.cc ... LIBS lib ...)
function(rover_add_bench)
  cmake_parse_arguments(B "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${B_NAME} ${B_SOURCES})
  target_link_libraries(${B_NAME} PRIVATE ${B_LIBS} benchmark::benchmark)
endfunction()

rover_add_bench(NAME stereo_bench SOURCES stereo_bench.cc
  LIBS rover_perception rover_sim_cameras common_options opencv_calib3d opencv_imgcodecs opencv_imgproc)
target_compile_definitions(stereo_bench PRIVATE ROVER_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
                           ROVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

rover_add_bench(NAME sim_physics_bench SOURCES sim_physics_bench.cc
                LIBS rover_sim common_kinematics common_options)

rover_add_bench(NAME sim_render_bench SOURCES sim_render_bench.cc LIBS rover_sim_cameras)

rover_add_bench(NAME micro_arm_ik_bench SOURCES micro_arm_ik_bench.cc LIBS common_kinematics)

# The archive's recording rate and its cost on a command's ack (needs the tests' loopback server).
if(TARGET test_support)
  rover_add_bench(NAME archive_bench SOURCES archive_bench.cc LIBS rover_archive test_support)
endif()

# State estimation: Zhang's registration at the thesis's map sizes, one estimator step.
rover_add_bench(NAME estimation_bench SOURCES estimation_bench.cc LIBS rover_estimation)

rover_add_bench(NAME segmentation_bench SOURCES segmentation_bench.cc
                LIBS rover_segmentation rover_sim_cameras common_options)

# One navigation cycle (terrain map, registration, EKF, map obstacles, flow decision), rendering excluded.
rover_add_bench(NAME navigation_cycle_bench SOURCES navigation_cycle_bench.cc
                LIBS rover_behaviors rover_planning rover_sim_rover common_options)
target_compile_definitions(navigation_cycle_bench PRIVATE ROVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Planning: one velocity query of the flow with 50 obstacles, one step of each planner.
rover_add_bench(NAME planning_bench SOURCES planning_bench.cc LIBS rover_planning)
# TLS against plain TCP through the transport seam: handshake and one frame's round trip.
rover_add_bench(NAME security_bench SOURCES security_bench.cc LIBS common_net)
# One executive cycle (terrain map, registration, EKF, segmentation and interest, the planner's
# decision), rendering and the arm's motion excluded.
rover_add_bench(NAME executive_cycle_bench SOURCES executive_cycle_bench.cc
                LIBS rover_behaviors rover_planning rover_sim_rover common_options)
target_compile_definitions(executive_cycle_bench PRIVATE ROVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
