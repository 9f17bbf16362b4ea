rover_add_test(NAME rover_body_test SOURCES rover_body_test.cc LIBS rover_sim)
rover_add_test(NAME stereo_renderer_test SOURCES stereo_renderer_test.cc LIBS rover_sim_cameras opencv_imgproc)
rover_add_test(NAME sim_sky_camera_test SOURCES sim_sky_camera_test.cc LIBS rover_sim_cameras opencv_imgproc)
rover_add_test(NAME sim_stereo_camera_test SOURCES sim_stereo_camera_test.cc LIBS rover_sim_cameras)
rover_add_test(NAME calibration_targets_test SOURCES calibration_targets_test.cc
               LIBS rover_sim_cameras opencv_calib3d opencv_features2d opencv_imgproc)
rover_add_test(NAME deploy_worlds_test SOURCES deploy_worlds_test.cc LIBS rover_sim common_options)
# The simulated yard's physics: drive slip and collisions, the arm's sensors, soil, sample cache
# and instrument tray.
rover_add_test(NAME sim_drive_test SOURCES sim_drive_test.cc LIBS rover_sim common_options)
rover_add_test(NAME sim_arm_test SOURCES sim_arm_test.cc LIBS rover_sim opencv_core)
rover_add_test(NAME sim_arm_defaults_test SOURCES sim_arm_defaults_test.cc LIBS rover_sim common_options)
target_compile_definitions(sim_arm_defaults_test PRIVATE ROVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
rover_add_test(NAME sim_faults_test SOURCES sim_faults_test.cc LIBS rover_sim)
