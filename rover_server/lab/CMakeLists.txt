add_executable(rover_lab rover_lab.cc sim_render_command.cc)
target_link_libraries(rover_lab PRIVATE common_options rover_proto CLI11::CLI11 rover_sim_cameras opencv_imgcodecs)
