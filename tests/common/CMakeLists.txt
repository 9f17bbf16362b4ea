rover_add_test(NAME common_test
  SOURCES frame_codec_test.cc options_loader_test.cc pose2_test.cc
  LIBS common_framing common_options common_geometry rover_proto)
