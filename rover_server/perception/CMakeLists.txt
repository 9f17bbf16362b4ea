# Terrain maps from stereo (thesis 3.1): wavelet, texture signature, interest points, epipolar
# correlation, triangulation, adaptive refinement.
add_library(rover_perception haar_wavelet.cc texture_signature.cc stereo_geometry.cc ncc_matcher.cc
            terrain_mapper.cc terrain_mesh.cc height_grid.cc world_map.cc calibrated_geometry.cc
            pixel_locator.cc texture_centroid.cc epipolar_refinement.cc shifted_window.cc)
target_link_libraries(rover_perception PUBLIC rover_proto common_status common_camera Eigen3::Eigen opencv_core
                      PRIVATE opencv_imgproc)
# Texture tracked between successive stereo pairs, for the state estimator.
add_library(rover_feature_tracks feature_tracker.cc)
target_link_libraries(rover_feature_tracks PUBLIC rover_perception opencv_core PRIVATE opencv_imgproc opencv_video)
