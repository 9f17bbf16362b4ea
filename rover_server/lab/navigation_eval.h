#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/navigation.pb.h"
#include "proto/options.pb.h"
#include "proto/world.pb.h"
#include "rover_server/behaviors/behavior.h"
#include "rover_server/behaviors/navigation_services.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/sim/sim_drive.h"
#include "rover_server/sim/sim_rover.h"

namespace rover {

// The navigation routines closed-loop in the simulated yard: the server's own GotoBehavior and
// RoamBehavior on the simulated hardware (simulated stereo -> terrain map -> registration -> EKF
// -> planner -> drive). The simulator's truth only grades: success is the TRUE position within
// success_radius_m of the goal; a collision is any contact the drive reports, or a wheel over a
// pit.
struct NavigationEvalOptions {
  proto::RoverConfig config;  // the rover's configuration (planning included); the run sets seeds
  std::string deploy_dir;     // resolves the config's relative files
  proto::PlannerChoice planner = proto::PLANNER_DEFAULT;
  double success_radius_m = 0.3;
  double tolerance_m = 0.0;   // the goto's own (0: the routine's default)
  std::uint32_t max_steps = 0;
  std::string out_dir;        // when set: TUM tracks and plots of the run
  bool verbose = false;       // a line a step on stderr
  // The drive goes exactly where it is told (no slip, no drift): the estimate is the truth, so
  // the planner is measured apart from the estimator.
  bool ideal_drive = false;
  bool obstacles_from_world_map = true;  // else from the latest terrain map only
};

// The parts one closed-loop run needs, built as rover_server builds them: the simulated rover on
// `world_spec` (SimDrive always, for its contacts; no real-time pacing; no look after motions, the
// routines look at each step), perception, the state estimate, the navigation services and a
// context for the behaviors. Shared by the evaluations that run the server's routines.
struct Loop {
  std::unique_ptr<SimRover> rover;
  SimDrive* drive = nullptr;
  std::unique_ptr<PerceptionService> perception;
  std::unique_ptr<RoverStateStore> state;
  std::unique_ptr<NavigationServices> services;
  BehaviorContext context;
};
StatusOr<Loop> MakeLoop(const proto::World& world_spec, const NavigationEvalOptions& options, std::uint64_t seed);

// The body's six wheels in the body frame, and whether one is over a pit at `pose` (a collision to
// the evaluations, as a contact is).
std::vector<Eigen::Vector2d> WheelPoints(const proto::PlanningRoverGeometry& geometry);
bool WheelInPit(const SimWorld& world, const Pose2& pose, const std::vector<Eigen::Vector2d>& wheels);

struct NavigationRun {
  std::uint64_t seed = 0;
  bool success = false;           // true position within success_radius_m of the goal
  bool completed = false;         // the routine said it arrived (by its estimate)
  std::string reason;             // the outcome's reason name; "ARRIVED_OFF_GOAL" when completed but not true
  std::string message;
  int steps = 0, forwards = 0, turns = 0;
  int collisions = 0, pit_entries = 0;
  double true_final_error_m = 0.0;
  double path_m = 0.0;            // true path length
  double astar_m = 0.0;           // the reference shortest path (0: none found)
  double straight_m = 0.0;        // start to goal
  double ekf_mean_m = 0.0, ekf_max_m = 0.0, ekf_final_m = 0.0;
  double look_ms_median = 0.0, decide_ms_median = 0.0;
  Eigen::Vector2d goal = Eigen::Vector2d::Zero();
  std::vector<Pose2> truth, estimate;
  std::vector<Eigen::Matrix3d> covariances;
};

// A random obstructed yard: 6 x 6 m with a seeded fill of small rocks, a start and a goal 2.8-4 m
// apart, and 1-3 large rocks (taller than a wheel can climb) set across the straight line between
// them, none designated. Drawn again (with the next sub-seed) until the goal is reachable by the
// A* reference and the straight line is blocked.
proto::World MakeObstructedYard(std::uint64_t seed, double half_width_m);

// One goto to the world's first goal.
StatusOr<NavigationRun> RunGotoTrial(const proto::World& world, const NavigationEvalOptions& options,
                                     std::uint64_t seed);

struct NavigationSweep {
  int worlds = 0, successes = 0, collisions = 0;
  double success_rate = 0.0, mean_steps = 0.0, path_ratio_vs_astar = 0.0;  // ratio: over successes
  std::map<std::string, int> failures;  // reason -> count
  std::vector<NavigationRun> runs;
};
NavigationSweep Summarize(std::vector<NavigationRun> runs);

// Roaming a dense rock field (thesis 3.2, 4.4) with the server's RoamBehavior.
struct RoamingRun {
  std::uint64_t seed = 0;
  int steps = 0, collisions = 0, pit_entries = 0, oscillation_locks = 0, oscillation_breaks = 0;
  double distance_m = 0.0;   // true path length
  std::string reason;        // the routine's reason when it did not complete
  std::string message;
};
// An oscillation lock: lock_window_steps steps in a row in which the true position never leaves a
// disc of lock_radius_m around where the window began (turning on the spot without finding a way).
struct RoamingEvalOptions {
  NavigationEvalOptions base;
  int steps = 200;
  int lock_window_steps = 36;
  double lock_radius_m = 0.15;
};
proto::World MakeDenseRockField(std::uint64_t seed);
StatusOr<RoamingRun> RunRoamingTrial(const proto::World& world, const RoamingEvalOptions& options, std::uint64_t seed);

}  // namespace rover
