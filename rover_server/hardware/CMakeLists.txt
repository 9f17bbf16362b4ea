# Pure-virtual seams between the autonomy and whatever moves: the simulator or a real rover.
add_library(rover_hardware INTERFACE)
target_include_directories(rover_hardware INTERFACE ${CMAKE_SOURCE_DIR})
target_link_libraries(rover_hardware INTERFACE common_geometry common_status opencv_core rover_proto)
