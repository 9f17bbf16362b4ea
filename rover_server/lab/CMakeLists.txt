add_executable(rover_lab rover_lab.cc stereo_command.cc sim_render_command.cc)
target_link_libraries(rover_lab PRIVATE rover_perception rover_sim_cameras common_options rover_proto CLI11::CLI11
                      opencv_imgcodecs opencv_imgproc)
