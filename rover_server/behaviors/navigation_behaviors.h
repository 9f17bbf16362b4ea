#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "proto/commands.pb.h"
#include "proto/planning.pb.h"
#include "rover_server/behaviors/behavior.h"
#include "rover_server/behaviors/command_factory.h"
#include "rover_server/behaviors/navigation_services.h"
#include "rover_server/planning/obstacle.h"
#include "rover_server/planning/step_decision.h"

namespace rover {

// What a routine does with its steps beyond what the planner decides.
struct NavigationRoutineLimits {
  std::uint32_t default_max_steps = 400;   // goto without max_steps
  std::uint32_t max_steps_limit = 2000;    // the largest goto max_steps or roam steps accepted
  double default_tolerance_m = 0.3;        // goto without tolerance_m
  double max_tolerance_m = 2.0;
  // "No progress": the best distance to the goal has not shrunk by progress_m in this many steps.
  std::uint32_t no_progress_steps = 60;
  double progress_m = 0.05;
  // An empty terrain map. To the thesis's semi-sparse stereo, plain soil with nothing rising from
  // it gives one, and the rover steps on by what the world map remembers. An empty map from a
  // blank image (grey-level spread below blank_image_stddev: black, saturated, no picture) is a
  // camera that sees nothing: the rover stops at once (REASON_NO_TERRAIN_MAP). With
  // empty_maps_to_stop > 0 it also stops after that many empty maps in a row.
  std::uint32_t empty_maps_to_stop = 0;
  double blank_image_stddev = 2.0;
  // roam: the yard's edge is a wall the cameras do not see; the avoider sees it as a fence of
  // points this far inside the edge (from the estimate, so the inset covers its error).
  double yard_fence_inset_m = 0.3;
  double yard_fence_height_m = 0.3;
};

// One step as it happened, for the evaluation and tests (the server does not listen).
struct NavigationStepRecord {
  std::uint32_t index = 0;
  StepDecision decision;
  Pose2 estimate_before, estimate_after;
  bool has_truth = false;
  Pose2 truth_after;
  std::size_t terrain_points = 0;
  int textured = 0;                 // grid points whose texture departs from the ground's, all levels
  std::size_t obstacles = 0;        // operator's and maps' the planner saw
  double look_ms = 0.0;             // terrain map + registration + filter (rendering excluded)
  double decide_ms = 0.0;           // map obstacles + decision
  bool collided = false;
};
using NavigationStepObserver = std::function<void(const NavigationStepRecord&)>;

// Shared by goto and roam: the planner options, the services, the limits, an optional observer.
struct NavigationSetup {
  proto::PlanningOptions planning;  // validated
  NavigationServices* services = nullptr;
  NavigationRoutineLimits limits;
  NavigationStepObserver observer;  // may be empty
};

// goto (thesis 3.4.1, fig. 3.31): each step looks (terrain map -> registration -> EKF), updates
// the obstacles (the operator's and those the world map has found), asks the flow navigator for
// one bang-bang step from the estimate, and drives it. Completes when the estimate is within
// tolerance of the goal. Fails with a reason: the goal inside an obstacle (also one found on the
// way), no progress for N steps, the step limit, a collision, every way blocked; stops safely on an
// empty terrain map or a missing or non-finite estimate. The final ack carries the track.
class GotoBehavior : public Behavior {
 public:
  GotoBehavior(const proto::GoTo& request, NavigationSetup setup);
  std::string Name() const override { return "goto"; }
  Outcome Run(BehaviorContext& context) override;

 private:
  proto::GoTo request_;
  NavigationSetup setup_;
};

// roam (thesis 3.2): each step looks, gives the terrain map to the reactive avoider (the box swept
// 1.5 m ahead at several headings, pits and unseen ground as hazards, oscillations broken by a
// 20-degree turn) and drives the step it picks, for `steps` steps or until stopped.
class RoamBehavior : public Behavior {
 public:
  RoamBehavior(std::uint32_t steps, NavigationSetup setup);
  std::string Name() const override { return "roam"; }
  Outcome Run(BehaviorContext& context) override;

 private:
  std::uint32_t steps_;
  NavigationSetup setup_;
};

bool IsNavigationRoutine(const proto::Command& command);

// Validates a goto or roam at the boundary and builds its behavior: a non-finite or out-of-range
// argument, a goal outside the yard or inside an operator obstacle (grown by the rover's size) is
// rejected here with its reason, before anything moves.
BehaviorOrRejection MakeNavigationBehavior(const proto::Command& command, const NavigationSetup& setup);

// The operator's obstacles as the planner models them.
std::vector<Obstacle> ToPlannerObstacles(const std::vector<proto::NavObstacle>& obstacles);
proto::NavObstacle ToWireObstacle(const Obstacle& obstacle);

}  // namespace rover
