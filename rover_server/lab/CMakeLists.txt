add_executable(rover_lab rover_lab.cc stereo_command.cc sim_render_command.cc arm_command.cc)
target_link_libraries(rover_lab PRIVATE rover_perception rover_sim_cameras common_options rover_proto CLI11::CLI11
                      opencv_imgcodecs opencv_imgproc rover_arm_eval)
# MicroArm-I's evaluation in the simulated yard (rover_lab eval arm), a library so tests run it small.
add_library(rover_arm_eval arm_eval.cc)
target_link_libraries(rover_arm_eval PUBLIC rover_manipulation rover_perception rover_sim rover_sim_cameras common_camera
                      opencv_calib3d opencv_imgproc)
