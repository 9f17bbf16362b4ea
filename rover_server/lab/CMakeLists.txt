# rover_lab's command-line arguments shared by its commands (and their tests).
add_library(rover_lab_args pose_argument.cc shard_argument.cc)
target_link_libraries(rover_lab_args PUBLIC common_status common_geometry)
# Evaluations shared by rover_lab and the tests.
add_library(rover_lab_eval stereo_eval.cc opencv_peer_map.cc)
target_link_libraries(rover_lab_eval PUBLIC rover_perception rover_sim_cameras opencv_calib3d opencv_imgproc opencv_imgcodecs)
# MicroArm-I's evaluation in the simulated yard (rover_lab eval arm), a library so tests run it small.
add_library(rover_arm_eval arm_eval.cc operator_stereo_locator.cc sim_rig_calibration.cc)
target_link_libraries(rover_arm_eval PUBLIC rover_manipulation rover_perception rover_calibration rover_sim rover_sim_cameras common_camera
                      opencv_calib3d opencv_imgproc)

# The localization trials (rover_lab eval localization) and PLY clouds for rover_lab register.
add_library(rover_localization_eval localization_eval.cc localization_plots.cc ply_reader.cc)
target_link_libraries(rover_localization_eval PUBLIC rover_behaviors rover_estimation rover_sim_rover common_options
                      opencv_imgproc opencv_imgcodecs)
# The navigation routines closed-loop (rover_lab eval navigation | roaming) and their A* reference.
add_library(rover_navigation_eval navigation_eval.cc astar_reference.cc)
target_link_libraries(rover_navigation_eval PUBLIC rover_lab_args rover_localization_eval rover_behaviors rover_planning rover_sim_rover)
# Sample segmentation graded against the renderer's truth (rover_lab eval segmentation).
add_library(rover_segmentation_eval segmentation_eval.cc)
target_link_libraries(rover_segmentation_eval PUBLIC rover_segmentation rover_sim_cameras rover_sim
                      PRIVATE opencv_imgproc opencv_imgcodecs)

# Thesis 4.6's run, graded (rover_lab eval roaming-acquisition).
add_library(rover_roaming_acquisition_eval roaming_acquisition_eval.cc roaming_acquisition_report.cc
            roaming_acquisition_plot.cc)
target_link_libraries(rover_roaming_acquisition_eval PUBLIC rover_navigation_eval rover_segmentation_eval
                      PRIVATE opencv_imgproc opencv_imgcodecs)

add_executable(rover_lab rover_lab.cc estimation_commands.cc stereo_command.cc sim_render_command.cc eval_stereo_command.cc
               eval_segmentation_command.cc eval_navigation_command.cc eval_roaming_acquisition_command.cc
               calibrate_command.cc sim_calibration_command.cc sky_command.cc arm_command.cc load_command.cc)
target_link_libraries(rover_lab PRIVATE rover_roaming_acquisition_eval rover_navigation_eval rover_localization_eval rover_lab_args rover_lab_eval rover_segmentation_eval rover_arm_eval rover_behaviors rover_calibration
                      rover_ground_truth rover_perception rover_sim_cameras common_options rover_proto CLI11::CLI11
                      opencv_imgcodecs opencv_imgproc ground_link)
