# The command cycle: commands become behaviors, run one at a time with progress and cancel.
add_library(rover_behaviors rover_state.cc drive_behaviors.cc command_factory.cc
            command_executor.cc drive_options.cc arm_behaviors.cc perception_service.cc look_behavior.cc
            state_keeper.cc segment_behavior.cc navigation_services.cc navigation_behaviors.cc
            safety_options.cc safety_monitor.cc stereo_target_tracker.cc
            executive.cc executive_sample.cc executive_request.cc)
target_link_libraries(rover_behaviors PUBLIC rover_hardware rover_proto common_status
                      common_geometry common_camera common_framing rover_perception rover_segmentation rover_manipulation
                      rover_estimation rover_feature_tracks rover_planning Threads::Threads PRIVATE opencv_imgcodecs common_options)
