# Shared test helpers: an in-process loopback server on the simulated rover, and a child-process
# runner with bounded waits.
add_library(test_support STATIC loopback_server.cc child_process.cc raw_client.cc test_pki.cc)
target_link_libraries(test_support PUBLIC rover_server_core rover_sim_rover rover_behaviors rover_ground_truth ground_link
                      common_options common_net spdlog::spdlog)
target_include_directories(test_support PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(test_support PUBLIC ROVER_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                           ROVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
