# MicroArm-I forward and closed-form inverse kinematics and Jacobian (thesis appendix A): shared by the simulator, the arm
# routines and the console's 3D view.
add_library(common_kinematics micro_arm_kinematics.cc micro_arm_ik.cc)
target_include_directories(common_kinematics PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(common_kinematics PUBLIC Eigen3::Eigen)
