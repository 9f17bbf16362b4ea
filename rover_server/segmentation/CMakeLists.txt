# Sample segmentation (thesis 3.5): texture and edges correlated into blobs, each located in 3-D,
# and the interest of eq. 3.27. Plain data in and out: no Qt, Asio or simulator.
add_library(rover_segmentation segmentation_options.cc interest.cc sample_segmenter.cc)
target_link_libraries(rover_segmentation PUBLIC rover_perception rover_proto common_status common_camera Eigen3::Eigen
                      opencv_core PRIVATE opencv_imgproc)
