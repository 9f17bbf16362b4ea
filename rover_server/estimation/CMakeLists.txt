# State estimation (thesis 3.3): registration of terrain maps and the EKF. Plain data in and out.
add_library(rover_estimation dual_quaternion_solver.cc icp_registration.cc pose_ekf.cc pose_estimator.cc
            estimation_options.cc correspondence_registration.cc)
target_link_libraries(rover_estimation PUBLIC rover_proto common_status common_geometry Eigen3::Eigen)
