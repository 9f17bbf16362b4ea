#pragma once
// A kinematic toy loop for the flow navigator (pure geometry, no simulator): random obstructed
// yards, a rover that executes each decided step exactly (or with a small seeded slip), and the
// true position checked against every obstacle after each motion.

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "proto/planning.pb.h"
#include "rover_server/planning/flow_navigator.h"
#include "rover_server/planning/obstacle.h"

namespace rover::toy {

struct Field {
  Yard yard;
  std::vector<Obstacle> obstacles;
  Pose2 start;
  Eigen::Vector2d goal = Eigen::Vector2d::Zero();
};

struct RunResult {
  bool arrived = false;
  int decisions = 0;
  int intrusions = 0;        // motions ending or passing with the true centre within the rover's radius of a rock
  std::string failure;       // empty on arrival
  double path_m = 0.0;
  std::vector<Pose2> track;  // true poses, start first
};

// A yard of 6 x 6 m with 3-8 rocks (circles and ellipses, some overlapping), a start and a goal at
// least 3 m apart with a rock across the straight line between them, both clear of every rock's
// reach and connected (a grid search over the free configuration space says so).
Field RandomField(std::uint64_t seed, double rover_radius_m, double clearance_m);

// Runs `navigator` (goal, yard and obstacles set here) from the field's start for at most
// max_decisions. slip: the standard deviation of each motion's error, as a fraction of it.
RunResult Run(const Field& field, FlowNavigator& navigator, double rover_radius_m, int max_decisions = 800,
              double slip = 0.0, std::uint64_t slip_seed = 0);

}  // namespace rover::toy
