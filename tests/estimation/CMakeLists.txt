rover_add_test(NAME estimation_test
  SOURCES registration_test.cc pose_ekf_test.cc
  LIBS rover_estimation)
rover_add_test(NAME localization_eval_test
  SOURCES ply_reader_test.cc localization_eval_test.cc
  LIBS rover_localization_eval rover_lab_args)
target_compile_definitions(localization_eval_test PRIVATE ROVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
