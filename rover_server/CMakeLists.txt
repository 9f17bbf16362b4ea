# The rover: autonomy, hardware seams, the simulated Mars yard and the server, one library a folder.
add_subdirectory(hardware)
add_subdirectory(perception)
add_subdirectory(estimation)
add_subdirectory(planning)
add_subdirectory(manipulation)
add_subdirectory(segmentation)
add_subdirectory(calibration)
add_subdirectory(ground_truth)
add_subdirectory(sim)
add_subdirectory(behaviors)
add_subdirectory(server)
add_subdirectory(archive)
add_subdirectory(lab)

add_executable(rover_server main.cc)
target_link_libraries(rover_server PRIVATE rover_server_core rover_archive rover_sim_rover rover_behaviors rover_estimation rover_ground_truth common_options
                      CLI11::CLI11 spdlog::spdlog)
