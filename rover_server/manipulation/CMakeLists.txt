# MicroArm-I's autonomy (thesis 2.1.2, 2.2.2, 2.2.3, 3.6, 4.7, appendix A): homing, hand-eye,
# inverse kinematics with limits, tip force from the strain gauges, the cache model, and the
# sample routines (acquire and cache, image, abrade, deploy, trench).
add_library(rover_manipulation manipulation_options.cc tip_force.cc hand_eye.cc cache_model.cc
            cache_file.cc sample_catalog.cc arm_controller.cc routine_common.cc acquire_routine.cc image_routine.cc
            abrade_routine.cc deploy_routine.cc trench_routine.cc)
target_link_libraries(rover_manipulation PUBLIC common_kinematics common_geometry common_status rover_hardware
                      rover_proto Eigen3::Eigen opencv_core PRIVATE opencv_imgcodecs)
