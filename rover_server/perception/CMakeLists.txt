# Terrain maps from stereo (thesis 3.1): wavelet, texture signature, interest points, epipolar
# correlation, triangulation, adaptive refinement.
add_library(rover_perception haar_wavelet.cc texture_signature.cc stereo_geometry.cc terrain_mesh.cc height_grid.cc
            world_map.cc calibrated_geometry.cc pixel_locator.cc texture_centroid.cc epipolar_refinement.cc shifted_window.cc)
# The terrain mapper, one file per stage of a frame (terrain_mapper_frame.h): options, entry and
# textures; the levels of refinement; the growth; the placement and filters.
target_sources(rover_perception PRIVATE terrain_mapper.cc terrain_mapper_levels.cc terrain_mapper_growth.cc
               terrain_mapper_filters.cc)
# The NCC matcher: window statistics, scores and Match() over a band; the row runs of rectified
# pairs; the SIMD kernels of each (ncc_kernels.h).
target_sources(rover_perception PRIVATE ncc_matcher.cc ncc_row_run.cc ncc_kernels.cc ncc_row_run_kernels.cc)
target_link_libraries(rover_perception PUBLIC rover_proto common_status common_camera Eigen3::Eigen opencv_core
                      PRIVATE opencv_imgproc)
# Texture tracked between successive stereo pairs, for the state estimator.
add_library(rover_feature_tracks feature_tracker.cc)
target_link_libraries(rover_feature_tracks PUBLIC rover_perception opencv_core PRIVATE opencv_imgproc opencv_video)
