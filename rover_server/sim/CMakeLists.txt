# The simulated Mars yard behind hardware/. Chosen in main.cc; the autonomy never names it.
add_library(rover_sim sim_clock.cc kinematic_drive.cc sim_options.cc world.cc rover_body.cc)
target_link_libraries(rover_sim PUBLIC rover_hardware rover_proto common_status common_options
                      Eigen3::Eigen Threads::Threads)
# Physics of the yard: slipping skid-steered drive, MicroArm-I with strain gauges, cache and tray.
target_sources(rover_sim PRIVATE sim_drive.cc roaming_eval.cc sim_arm_options.cc sim_rover_pose.cc sim_arm.cc
               sample_cache.cc excavation_map.cc sim_instrument_tray.cc sim_faults.cc)
target_link_libraries(rover_sim PUBLIC common_kinematics)
# Dead-reckoning error of the drive on seeded roaming runs (tuning against thesis table 4.1).
add_executable(sim_drive_eval sim_drive_eval.cc)
target_link_libraries(sim_drive_eval PRIVATE rover_sim common_options CLI11::CLI11)

# The simulated cameras: ray-cast navigation stereo pair, overhead sky camera, calibration targets.
add_library(rover_sim_cameras stereo_renderer.cc sim_stereo_camera.cc sim_sky_camera.cc calibration_targets.cc)
# The ray caster behind them (render_scene.h), one file per job: the scene's construction, the
# terrain's height grid and ray intersection, textures and soil, rocks and their shadows, ground
# shading, the rover seen from above, one frame's tracing, the camera's rays, the sensor.
target_sources(rover_sim_cameras PRIVATE render_scene.cc render_height_grid.cc render_noise.cc render_textures.cc
               render_rocks.cc render_shadows.cc render_rover.cc render_frame.cc
               ray_grid.cc sensor_exposure.cc)
target_link_libraries(rover_sim_cameras PUBLIC rover_sim common_camera rover_proto opencv_core)
# The renderer never reads errno: let sqrt compile to one instruction in the per-pixel loops.
target_compile_options(rover_sim_cameras PRIVATE -fno-math-errno)

# The whole simulated rover assembled from a RoverConfig (the server's and the tests' hardware).
add_library(rover_sim_rover sim_rover.cc)
target_link_libraries(rover_sim_rover PUBLIC rover_sim rover_sim_cameras)
