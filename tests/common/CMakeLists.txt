rover_add_test(NAME camera_model_test SOURCES camera_model_test.cc LIBS common_camera opencv_calib3d)
rover_add_test(NAME stereo_rig_test SOURCES stereo_rig_test.cc LIBS common_camera)
