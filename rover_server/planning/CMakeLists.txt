# Planning (thesis 3.2, 3.4): reactive avoidance, the potential-flow field and navigator, and the
# obstacles found in the maps. Plain data in and out (Eigen, option messages); no OpenCV, Qt or
# simulator.
add_library(rover_planning obstacle.cc step_decision.cc planning_options.cc potential_flow.cc flow_navigator.cc
            reactive_avoider.cc map_obstacles.cc grid_astar.cc)
target_link_libraries(rover_planning PUBLIC rover_proto common_status common_geometry Eigen3::Eigen)
