# The simulated Mars yard behind hardware/. Chosen in main.cpp; the autonomy never names it.
add_library(rover_sim sim_clock.cc kinematic_drive.cc sim_options.cc world.cc)
target_link_libraries(rover_sim PUBLIC rover_hardware rover_proto common_status common_options
                      Eigen3::Eigen Threads::Threads)
