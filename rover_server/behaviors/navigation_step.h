#pragma once

// The pieces of one navigation step (fig. 3.31) that goto, roam and the executive share: the look
// and what it means for the step, the obstacles the flow planner sees, one bang-bang drive step,
// and the step's record. Each routine composes them in its own order.

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "proto/navigation.pb.h"
#include "rover_server/behaviors/behavior.h"
#include "rover_server/behaviors/navigation_behaviors.h"
#include "rover_server/behaviors/navigation_services.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/planning/map_obstacles.h"
#include "rover_server/planning/obstacle.h"
#include "rover_server/planning/step_decision.h"

namespace rover {

Yard ToYard(const YardBounds& bounds);
proto::TrackPoint MakeTrackPoint(const Pose2& estimate, const std::optional<Pose2>& truth);
// The simulator's truth when the hardware has one (evaluation and tests; never steers the rover).
std::optional<Pose2> TruePose(BehaviorContext& context);
// The rover-frame points of a look, as the planners take them.
std::vector<Eigen::Vector3f> RoverPoints(const proto::TerrainMapData& data);

// One bang-bang step on the drive, without the look that drive_forward and rotate add after
// their motion (the routine looks at the start of its next step).
struct StepResult {
  DriveResult drive;
  bool ok() const { return drive.fault.empty() && !drive.collided && !drive.stopped; }
};
StepResult DriveStep(BehaviorContext& context, const StepDecision& decision);

// After one step: the step count, the track and its length from the new estimate (and the truth,
// where a simulator gives one), and the step's record to the observer.
void RecordStep(BehaviorContext& context, std::uint32_t step, const StepResult& driven,
                const NavigationStepObserver& observer, proto::NavigationResult* result,
                NavigationStepRecord* record);
// The failure a finished drive step means, if any: a drive fault, a collision, a stop.
std::optional<Outcome> DriveFailure(const StepResult& step, std::uint32_t index);

// What a step's look gave: the points, or the reason to stop.
struct LookOutcome {
  std::optional<Outcome> failure;
  std::vector<Eigen::Vector3f> points_rover_m;
  double ms = 0.0;     // terrain map + registration (+ its own map and feature tracks); rendering excluded
  int textured = 0;    // grid points whose texture departs from the ground's
  bool blank = false;  // the left image has no picture in it
};
// Looks (stereo pair -> terrain map -> registration -> EKF), then ExamineLook.
LookOutcome LookForStep(BehaviorContext& context, std::uint32_t* empty_in_a_row, const NavigationRoutineLimits& limits);
// A look's points and timing, or the reason to stop: the look failed, an empty map from a blank
// image, or `limits.empty_maps_to_stop` empty maps in a row (`empty_in_a_row` counts them).
LookOutcome ExamineLook(const StatusOr<PerceptionService::LookResult>& looked, std::uint32_t* empty_in_a_row,
                        const NavigationRoutineLimits& limits);

// The yard's edge, inset, as rover-frame points the reactive avoider counts like a rock's.
void AddYardFence(const YardBounds& yard, const Pose2& T_world_rover, double inset_m, double height_m,
                  double reach_m, std::vector<Eigen::Vector3f>* points_rover_m);
// Whether the world map has an obstacle inside the circle the rover sweeps turning in place.
bool RockInsideTurn(const PerceptionService& perception, const MapObstacleFinder& finder, const Pose2& T_world_rover,
                    double radius_m);
// The flow planner's obstacles this step: the operator's and the maps' (the world map's or the
// latest terrain map's, by setup.limits.obstacles_from_world_map), merged.
std::vector<Obstacle> StepObstacles(const NavigationSetup& setup, const PerceptionService& perception,
                                    const MapObstacleFinder& finder, const std::vector<Eigen::Vector3f>& points_rover_m,
                                    const Pose2& T_world_rover);
// The failure for a missing or non-finite estimate.
Outcome NoEstimate();

}  // namespace rover
