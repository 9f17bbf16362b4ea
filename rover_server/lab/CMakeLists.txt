add_executable(rover_lab rover_lab.cc)
target_link_libraries(rover_lab PRIVATE common_options rover_proto CLI11::CLI11)
