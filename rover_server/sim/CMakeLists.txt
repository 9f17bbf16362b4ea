# The simulated Mars yard behind hardware/. Chosen in main.cpp; the autonomy never names it.
add_library(rover_sim sim_clock.cc kinematic_drive.cc sim_options.cc world.cc)
target_link_libraries(rover_sim PUBLIC rover_hardware rover_proto common_status common_options
                      Eigen3::Eigen Threads::Threads)
# Physics of the yard: slipping skid-steered drive, MicroArm-I with strain gauges, cache and tray.
target_sources(rover_sim PRIVATE sim_drive.cc roaming_eval.cc sim_arm.cc sim_rover.cc)
target_link_libraries(rover_sim PUBLIC common_kinematics)
# Dead-reckoning error of the drive on seeded roaming runs (tuning against thesis table 4.1).
add_executable(sim_drive_eval sim_drive_eval.cc)
target_link_libraries(sim_drive_eval PRIVATE rover_sim common_options CLI11::CLI11)
