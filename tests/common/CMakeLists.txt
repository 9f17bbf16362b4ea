rover_add_test(NAME common_test
  SOURCES frame_codec_test.cc options_loader_test.cc pose2_test.cc
  LIBS common_framing common_options common_geometry rover_proto)
rover_add_test(NAME camera_model_test SOURCES camera_model_test.cc LIBS common_camera opencv_calib3d)
rover_add_test(NAME stereo_rig_test SOURCES stereo_rig_test.cc LIBS common_camera)
# MicroArm-I's forward and inverse kinematics (common/kinematics).
rover_add_test(NAME micro_arm_kinematics_test SOURCES micro_arm_kinematics_test.cc LIBS common_kinematics)
rover_add_test(NAME micro_arm_ik_test SOURCES micro_arm_ik_test.cc LIBS common_kinematics)
# The transport seam (common/net): queue bounds, write timeout, keepalive, the bulk-write gate. It
# needs only common_net (and tests/support/wait_for.h, a header), not the simulated rover.
rover_add_test(NAME framed_channel_test SOURCES framed_channel_test.cc LIBS common_net)
