rover_add_test(NAME rover_body_test SOURCES rover_body_test.cc LIBS rover_sim)
rover_add_test(NAME stereo_renderer_test SOURCES stereo_renderer_test.cc LIBS rover_sim_cameras opencv_imgproc)
rover_add_test(NAME sim_sky_camera_test SOURCES sim_sky_camera_test.cc LIBS rover_sim_cameras opencv_imgproc)
rover_add_test(NAME sim_stereo_camera_test SOURCES sim_stereo_camera_test.cc LIBS rover_sim_cameras)
rover_add_test(NAME calibration_targets_test SOURCES calibration_targets_test.cc
               LIBS rover_sim_cameras opencv_calib3d opencv_features2d opencv_imgproc)
rover_add_test(NAME sim_render_command_test
               SOURCES sim_render_command_test.cc ${CMAKE_SOURCE_DIR}/rover_server/lab/sim_render_command.cc
               LIBS rover_lab_args rover_sim_cameras CLI11::CLI11 opencv_imgcodecs opencv_imgproc)
rover_add_test(NAME deploy_worlds_test SOURCES deploy_worlds_test.cc LIBS rover_sim common_options)
rover_add_test(NAME stereo_eval_test SOURCES stereo_eval_test.cc LIBS rover_lab_eval rover_behaviors common_options)
rover_add_test(NAME eval_stereo_command_test
               SOURCES eval_stereo_command_test.cc ${CMAKE_SOURCE_DIR}/rover_server/lab/eval_stereo_command.cc
               LIBS rover_lab_args rover_lab_eval rover_behaviors common_options rover_proto CLI11::CLI11)
