add_library(ground_cli_steps cli_steps.cc json_text.cc)
target_link_libraries(ground_cli_steps PUBLIC rover_proto common_status)

add_executable(rover_cli rover_cli.cc)
target_link_libraries(rover_cli PRIVATE ground_cli_steps ground_link CLI11::CLI11)

# The archive commands read a mission archive file; they never connect.
add_library(ground_cli_archive archive_commands.cc)
target_link_libraries(ground_cli_archive PUBLIC rover_archive rover_proto ground_cli_steps)
target_link_libraries(rover_cli PRIVATE ground_cli_archive)
