# Sample segmentation (thesis 3.5): each stage on drawn images, the 3-D location and the close
# samples on rendered ones, the interest function, and the evaluation's grading.
rover_add_test(NAME segmentation_test SOURCES sample_segmenter_test.cc interest_test.cc
  LIBS rover_segmentation rover_sim_cameras common_options opencv_imgproc)
rover_add_test(NAME segmentation_eval_test SOURCES segmentation_eval_test.cc
  LIBS rover_segmentation_eval common_options)
