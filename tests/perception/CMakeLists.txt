rover_add_test(NAME perception_test
  SOURCES haar_wavelet_test.cc texture_signature_test.cc ncc_matcher_test.cc terrain_mapper_test.cc
          terrain_products_test.cc texture_centroid_test.cc epipolar_refinement_test.cc shifted_window_test.cc
          calibrated_geometry_test.cc
  LIBS rover_perception common_options opencv_imgproc opencv_imgcodecs)
target_compile_definitions(perception_test PRIVATE ROVER_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
                           ROVER_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
