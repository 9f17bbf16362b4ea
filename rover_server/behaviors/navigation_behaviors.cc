#include "rover_server/behaviors/navigation_behaviors.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>

#include "common/geometry/pose2.h"
#include "rover_server/behaviors/command_factory.h"
#include "rover_server/behaviors/navigation_step.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/planning/flow_navigator.h"
#include "rover_server/planning/map_obstacles.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/planning/reactive_avoider.h"

namespace rover {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::string Format(const char* format, double a = 0.0, double b = 0.0, double c = 0.0) {
  char text[240];
  std::snprintf(text, sizeof(text), format, a, b, c);
  return text;
}

bool Finite(const RoverStateSnapshot& s) {
  return std::isfinite(s.T_world_rover.x_m) && std::isfinite(s.T_world_rover.y_m) &&
         std::isfinite(s.T_world_rover.yaw_rad) && s.covariance.allFinite();
}

}  // namespace

// The step's pieces goto, roam and the executive share (navigation_step.h).

Yard ToYard(const YardBounds& bounds) {
  Yard yard;
  yard.min_x_m = 0.0;
  yard.min_y_m = 0.0;
  yard.max_x_m = bounds.size_x_m;
  yard.max_y_m = bounds.size_y_m;
  return yard;
}

proto::TrackPoint MakeTrackPoint(const Pose2& estimate, const std::optional<Pose2>& truth) {
  proto::TrackPoint p;
  p.set_x_m(estimate.x_m);
  p.set_y_m(estimate.y_m);
  p.set_yaw_rad(estimate.yaw_rad);
  if (truth) {
    p.set_has_truth(true);
    p.set_true_x_m(truth->x_m);
    p.set_true_y_m(truth->y_m);
    p.set_true_yaw_rad(truth->yaw_rad);
  }
  return p;
}

std::optional<Pose2> TruePose(BehaviorContext& context) {
  if (!context.hardware->ground_truth) return std::nullopt;
  return context.hardware->ground_truth->TruePose();
}

// The rover-frame points of the look, as the planners take them.
std::vector<Eigen::Vector3f> RoverPoints(const proto::TerrainMapData& data) {
  std::vector<Eigen::Vector3f> points;
  points.reserve(data.points_xyz_m_size() / 3);
  for (int i = 0; i + 2 < data.points_xyz_m_size(); i += 3) {
    points.emplace_back(data.points_xyz_m(i), data.points_xyz_m(i + 1), data.points_xyz_m(i + 2));
  }
  return points;
}

StepResult DriveStep(BehaviorContext& context, const StepDecision& decision) {
  DriveInterface* drive = context.hardware->drive;
  StepResult out;
  if (decision.action == StepDecision::Action::kForward) {
    out.drive = drive->Forward(decision.distance_m / drive->NominalSpeedMPerS());
  } else {
    out.drive = drive->TurnInPlace(std::abs(decision.turn_rad) / drive->NominalTurnRateRadPerS(),
                                   decision.turn_rad >= 0.0 ? TurnDirection::kLeft : TurnDirection::kRight);
  }
  context.state->ApplyOdometry(out.drive);
  return out;
}

// After one step of goto or roam: the step count, the track and its length from the new
// estimate (and the truth, where a simulator gives one), and the step's record to the observer.
void RecordStep(BehaviorContext& context, std::uint32_t step, const StepResult& driven,
                const NavigationStepObserver& observer, proto::NavigationResult* result,
                NavigationStepRecord* record) {
  result->set_steps(step + 1);
  const RoverStateSnapshot after = context.state->Snapshot();
  const std::optional<Pose2> truth = TruePose(context);
  const proto::TrackPoint& previous = result->track(result->track_size() - 1);
  result->set_distance_m(result->distance_m() +
                         std::hypot(after.T_world_rover.x_m - previous.x_m(), after.T_world_rover.y_m - previous.y_m()));
  *result->add_track() = MakeTrackPoint(after.T_world_rover, truth);
  record->estimate_after = after.T_world_rover;
  record->has_truth = truth.has_value();
  if (truth) record->truth_after = *truth;
  record->collided = driven.drive.collided;
  if (observer) observer(*record);
}

std::optional<Outcome> DriveFailure(const StepResult& step, std::uint32_t index) {
  if (!step.drive.fault.empty()) {
    return Outcome::Failed(proto::REASON_HARDWARE_FAULT, "drive fault at step " + std::to_string(index) + ": " +
                                                             step.drive.fault);
  }
  if (step.drive.collided) {
    return Outcome::Failed(proto::REASON_COLLISION, "collision at step " + std::to_string(index));
  }
  if (step.drive.stopped) return Outcome::Cancelled("stopped at step " + std::to_string(index));
  return std::nullopt;
}

LookOutcome LookForStep(BehaviorContext& context, std::uint32_t* empty_in_a_row, const NavigationRoutineLimits& limits) {
  return ExamineLook(context.perception->Look(*context.hardware, *context.state, context.publisher), empty_in_a_row,
                     limits);
}

LookOutcome ExamineLook(const StatusOr<PerceptionService::LookResult>& looked, std::uint32_t* empty_in_a_row,
                        const NavigationRoutineLimits& limits) {
  const std::uint32_t empty_limit = limits.empty_maps_to_stop;
  LookOutcome out;
  if (!looked.ok()) {
    out.failure = Outcome::Failed(proto::REASON_HARDWARE_FAULT, "look failed: " + looked.status().message());
    return out;
  }
  out.ms = looked->map->times.total_ms + looked->registration_map_ms + looked->feature_tracking_ms +
           looked->registration.time_ms;
  out.points_rover_m = RoverPoints(looked->data);
  out.blank = looked->left_stddev < limits.blank_image_stddev;
  for (const TerrainLevelStats& level : looked->map->levels) out.textured += level.interesting;
  if (out.points_rover_m.empty() && out.blank) {
    out.failure = Outcome::Failed(proto::REASON_NO_TERRAIN_MAP,
                                  "the terrain map is empty and the camera's image blank: the rover cannot see what is "
                                  "ahead, so it stopped");
  } else if (out.points_rover_m.empty()) {
    if (empty_limit > 0 && ++*empty_in_a_row >= empty_limit) {
      out.failure = Outcome::Failed(proto::REASON_NO_TERRAIN_MAP,
                                    "the terrain map was empty " + std::to_string(*empty_in_a_row) +
                                        " times in a row: the rover cannot see what is ahead, so it stopped");
    }
  } else {
    *empty_in_a_row = 0;
  }
  return out;
}


// The yard's edge, inset, as rover-frame points the reactive avoider counts like a rock's.
void AddYardFence(const YardBounds& yard, const Pose2& T_world_rover, double inset_m, double height_m,
                  double reach_m, std::vector<Eigen::Vector3f>* points_rover_m) {
  const double x0 = inset_m, y0 = inset_m, x1 = yard.size_x_m - inset_m, y1 = yard.size_y_m - inset_m;
  const double c = std::cos(T_world_rover.yaw_rad), s = std::sin(T_world_rover.yaw_rad);
  auto add = [&](double wx, double wy) {
    const double dx = wx - T_world_rover.x_m, dy = wy - T_world_rover.y_m;
    const double x = c * dx + s * dy, y = -s * dx + c * dy;
    if (x > 0.0 && std::hypot(x, y) <= reach_m) points_rover_m->emplace_back(x, y, height_m);
  };
  constexpr double kSpacingM = 0.05;
  for (double t = x0; t <= x1; t += kSpacingM) {
    add(t, y0);
    add(t, y1);
  }
  for (double t = y0; t <= y1; t += kSpacingM) {
    add(x0, t);
    add(x1, t);
  }
}

// Whether the world map has an obstacle inside the circle the rover sweeps turning in place.
bool RockInsideTurn(const PerceptionService& perception, const MapObstacleFinder& finder, const Pose2& T_world_rover,
                    double radius_m) {
  std::size_t maps = 0;
  std::vector<Eigen::Vector3f> points;
  for (const WorldMap::Voxel& v : perception.WorldMapVoxels(&maps)) {
    const Eigen::Vector3f p = v.mean_m();
    if (std::hypot(p.x() - T_world_rover.x_m, p.y() - T_world_rover.y_m) < radius_m + 0.5) points.push_back(p);
  }
  const Eigen::Vector2d c(T_world_rover.x_m, T_world_rover.y_m);
  for (const Obstacle& o : finder.FromWorldPoints(points, T_world_rover)) {
    if (o.SignedDistance(c) < radius_m) return true;
  }
  return false;
}

Outcome NoEstimate() {
  return Outcome::Failed(proto::REASON_NO_ESTIMATE,
                         "the pose estimate is missing or not finite: the rover stopped rather than drive blind");
}

std::vector<Obstacle> StepObstacles(const NavigationSetup& setup, const PerceptionService& perception,
                                    const MapObstacleFinder& finder, const std::vector<Eigen::Vector3f>& points_rover_m,
                                    const Pose2& T_world_rover) {
  // The operator's (read each step: one designated on the way counts at once) and what the world
  // map has found so far.
  const std::vector<Obstacle> operator_obstacles = ToPlannerObstacles(setup.services->OperatorObstacles());
  std::vector<Obstacle> map_obstacles;
  if (setup.limits.obstacles_from_world_map) {
    std::vector<Eigen::Vector3f> world_points;
    std::size_t maps = 0;
    for (const WorldMap::Voxel& v : perception.WorldMapVoxels(&maps)) world_points.push_back(v.mean_m());
    map_obstacles = finder.FromWorldPoints(world_points, T_world_rover);
  } else {
    map_obstacles = finder.FromTerrainMap(points_rover_m, T_world_rover);
  }
  return MergeObstacleSources(operator_obstacles, map_obstacles, setup.planning.map_obstacles().same_obstacle_m());
}

namespace {

// CheckGoal's refusal as a reason: outside the yard (or too near its edge for the rover's
// centre), else inside an obstacle.
proto::Reason ReasonForGoal(const proto::PlanningOptions& planning, const Yard& yard, const Eigen::Vector2d& goal_m) {
  const double margin = planning.flow().yard_margin_m() > 0.0 ? planning.flow().yard_margin_m()
                                                               : RoverRadiusM(planning.rover());
  return yard.Contains(goal_m, margin) ? proto::REASON_GOAL_IN_OBSTACLE : proto::REASON_GOAL_OUTSIDE_YARD;
}

void Attach(Outcome& outcome, const proto::NavigationResult& result) {
  outcome.has_navigation_result = true;
  outcome.navigation_result = result;
}

// Clears the routine's status whichever way Run returns.
struct RoutineStatusGuard {
  NavigationServices* services;
  ~RoutineStatusGuard() {
    if (services) services->ClearRoutine();
  }
};

}  // namespace

bool IsNavigationRoutine(const proto::Command& command) {
  return command.kind_case() == proto::Command::kGoto || command.kind_case() == proto::Command::kRoam;
}

std::vector<Obstacle> ToPlannerObstacles(const std::vector<proto::NavObstacle>& obstacles) {
  std::vector<Obstacle> out;
  out.reserve(obstacles.size());
  for (const proto::NavObstacle& o : obstacles) {
    const Eigen::Vector2d c(o.center().x_m(), o.center().y_m());
    const Obstacle::Source source =
        o.source() == proto::OBSTACLE_SOURCE_MAP ? Obstacle::Source::kMap : Obstacle::Source::kOperator;
    if (o.semi_major_m() > 0.0 && o.semi_minor_m() > 0.0 && o.semi_major_m() != o.semi_minor_m()) {
      out.push_back(Obstacle::Ellipse(c, o.semi_major_m(), o.semi_minor_m(), o.orientation_rad(), o.id(), source));
    } else {
      out.push_back(Obstacle::Circle(c, o.radius_m(), o.id(), source));
    }
  }
  return out;
}

proto::NavObstacle ToWireObstacle(const Obstacle& o) {
  proto::NavObstacle out;
  out.set_id(o.id);
  out.set_source(o.source == Obstacle::Source::kMap ? proto::OBSTACLE_SOURCE_MAP : proto::OBSTACLE_SOURCE_OPERATOR);
  out.mutable_center()->set_x_m(o.center_m.x());
  out.mutable_center()->set_y_m(o.center_m.y());
  out.set_radius_m(o.BoundingRadius());
  if (o.shape == Obstacle::Shape::kEllipse) {
    out.set_semi_major_m(o.semi_major_m);
    out.set_semi_minor_m(o.semi_minor_m);
    out.set_orientation_rad(o.orientation_rad);
  } else {
    out.set_semi_major_m(o.radius_m);
    out.set_semi_minor_m(o.radius_m);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// goto

GotoBehavior::GotoBehavior(const proto::GoTo& request, NavigationSetup setup)
    : request_(request), setup_(std::move(setup)) {}

Outcome GotoBehavior::Run(BehaviorContext& context) {
  NavigationServices& services = *setup_.services;
  RoutineStatusGuard guard{&services};
  const NavigationRoutineLimits& limits = setup_.limits;
  const Eigen::Vector2d goal(request_.x_m(), request_.y_m());
  const double tolerance_m = request_.tolerance_m() > 0.0 ? request_.tolerance_m() : limits.default_tolerance_m;
  const std::uint32_t max_steps = request_.max_steps() > 0 ? request_.max_steps() : limits.default_max_steps;
  const Yard yard = ToYard(services.yard());

  proto::NavigationResult result;
  result.set_routine("goto");
  result.mutable_goal()->set_x_m(goal.x());
  result.mutable_goal()->set_y_m(goal.y());
  result.set_tolerance_m(tolerance_m);
  auto finish = [&](Outcome outcome) {
    const RoverStateSnapshot s = context.state->Snapshot();
    result.set_final_error_m(std::hypot(s.T_world_rover.x_m - goal.x(), s.T_world_rover.y_m - goal.y()));
    Attach(outcome, result);
    return outcome;
  };

  if (!Finite(context.state->Snapshot())) return finish(NoEstimate());
  if (!context.perception) {
    return finish(Outcome::Failed(proto::REASON_HARDWARE_FAULT, "no calibrated stereo cameras: goto needs to see"));
  }
  auto navigator = FlowNavigator::Create(setup_.planning.flow(), setup_.planning.rover());
  auto finder = MapObstacleFinder::Create(setup_.planning.map_obstacles(), setup_.planning.rover());
  if (!navigator.ok() || !finder.ok()) {
    return finish(Outcome::Failed(proto::REASON_INTERNAL, "planner options: " +
                                                             (navigator.ok() ? finder.status() : navigator.status()).message()));
  }
  navigator->SetYard(yard);
  navigator->SetGoal(goal, tolerance_m);
  navigator->ResetHistory();

  proto::NavigationStatus status;
  status.set_routine("goto");
  *status.mutable_goal() = result.goal();
  status.set_tolerance_m(tolerance_m);
  status.set_max_steps(max_steps);
  status.set_planner(request_.planner() == proto::PLANNER_THESIS ? "thesis" : "improved");

  {
    const RoverStateSnapshot s = context.state->Snapshot();
    if (!Finite(s)) return finish(NoEstimate());
    *result.add_track() = MakeTrackPoint(s.T_world_rover, TruePose(context));
  }
  const double start_distance = std::max(
      tolerance_m, std::hypot(context.state->Snapshot().T_world_rover.x_m - goal.x(),
                              context.state->Snapshot().T_world_rover.y_m - goal.y()));
  double best_distance = std::numeric_limits<double>::infinity();
  std::uint32_t best_step = 0, empty_maps = 0;
  std::string last_why;
  context.report_progress(0.0);

  for (std::uint32_t step = 0; step < max_steps; ++step) {
    if (context.cancelled()) return finish(Outcome::Cancelled("stopped at step " + std::to_string(step)));
    NavigationStepRecord record;
    record.index = step;
    LookOutcome look = LookForStep(context, &empty_maps, limits);
    if (look.failure) return finish(*look.failure);
    record.look_ms = look.ms;
    record.terrain_points = look.points_rover_m.size();
    record.textured = look.textured;

    const Clock::time_point decide_start = Clock::now();
    const RoverStateSnapshot s = context.state->Snapshot();
    if (!Finite(s)) return finish(NoEstimate());
    record.estimate_before = s.T_world_rover;
    const std::vector<Obstacle> obstacles =
        StepObstacles(setup_, *context.perception, *finder, look.points_rover_m, s.T_world_rover);
    navigator->SetObstacles(obstacles);
    record.obstacles = obstacles.size();
    if (Status goal_ok = navigator->CheckGoal(); !goal_ok.ok()) {
      return finish(Outcome::Failed(ReasonForGoal(setup_.planning, yard, goal), goal_ok.message()));
    }
    const StepDecision decision = navigator->Decide(s.T_world_rover, s.covariance);
    record.decide_ms = MsSince(decide_start);
    record.decision = decision;
    last_why = decision.why;
    result.set_last_decision(decision.why);

    const double distance = std::hypot(s.T_world_rover.x_m - goal.x(), s.T_world_rover.y_m - goal.y());
    status.set_step(step);
    status.set_distance_to_goal_m(distance);
    status.set_last_decision(std::string(ActionName(decision.action)) + ": " + decision.why);
    status.set_planned_heading_rad(decision.desired_heading_rad);
    status.clear_obstacles();
    for (const Obstacle& o : obstacles) *status.add_obstacles() = ToWireObstacle(o);
    services.SetStatus(status);

    if (decision.action == StepDecision::Action::kArrived) {
      result.set_steps(step);
      return finish(Outcome::Completed(Format("arrived: the estimate is %.3f m from the goal (tolerance %.2f m)",
                                              distance, tolerance_m)));
    }
    if (decision.action == StepDecision::Action::kStop) {
      result.set_steps(step);
      return finish(Outcome::Failed(decision.refusal ? proto::REASON_BLOCKED : proto::REASON_BLOCKED,
                                    "the planner stopped the rover: " + decision.why));
    }
    if (distance < best_distance - limits.progress_m) {
      best_distance = distance;
      best_step = step;
    } else if (step - best_step >= limits.no_progress_steps) {
      result.set_steps(step);
      return finish(Outcome::Failed(
          proto::REASON_NO_PROGRESS,
          Format("no progress for %.0f steps: the estimate came no closer than %.2f m to the goal",
                 limits.no_progress_steps, best_distance)));
    }

    const StepResult driven = DriveStep(context, decision);
    if (decision.action == StepDecision::Action::kForward) {
      result.set_forwards(result.forwards() + 1);
    } else {
      result.set_turns(result.turns() + 1);
    }
    RecordStep(context, step, driven, setup_.observer, &result, &record);
    if (auto failure = DriveFailure(driven, step)) return finish(*failure);
    context.report_progress(std::clamp(1.0 - distance / start_distance, 0.0, 0.99));
  }
  return finish(Outcome::Failed(proto::REASON_STEP_LIMIT,
                                Format("used its %.0f steps without arriving; last: ", max_steps) + last_why));
}

// ---------------------------------------------------------------------------------------------
// roam

RoamBehavior::RoamBehavior(std::uint32_t steps, NavigationSetup setup) : steps_(steps), setup_(std::move(setup)) {}

Outcome RoamBehavior::Run(BehaviorContext& context) {
  NavigationServices& services = *setup_.services;
  RoutineStatusGuard guard{&services};
  proto::NavigationResult result;
  result.set_routine("roam");
  auto finish = [&](Outcome outcome) {
    Attach(outcome, result);
    return outcome;
  };
  if (!Finite(context.state->Snapshot())) return finish(NoEstimate());
  if (!context.perception) {
    return finish(Outcome::Failed(proto::REASON_HARDWARE_FAULT, "no calibrated stereo cameras: roam needs to see"));
  }
  auto avoider = ReactiveAvoider::Create(setup_.planning.reactive(), setup_.planning.rover());
  if (!avoider.ok()) return finish(Outcome::Failed(proto::REASON_INTERNAL, "planner options: " + avoider.status().message()));
  avoider->Reset();
  proto::NavigationStatus status;
  status.set_routine("roam");
  status.set_max_steps(steps_);
  status.set_planner("reactive");
  for (const proto::NavObstacle& o : services.OperatorObstacles()) *status.add_obstacles() = o;
  {
    const RoverStateSnapshot s = context.state->Snapshot();
    if (!Finite(s)) return finish(NoEstimate());
    *result.add_track() = MakeTrackPoint(s.T_world_rover, TruePose(context));
  }
  std::uint32_t empty_maps = 0;
  auto finder = MapObstacleFinder::Create(setup_.planning.map_obstacles(), setup_.planning.rover());
  if (!finder.ok()) return finish(Outcome::Failed(proto::REASON_INTERNAL, "planner options: " + finder.status().message()));
  const double turn_radius_m = RoverRadiusM(setup_.planning.rover());
  bool last_forward = false;
  context.report_progress(0.0);
  for (std::uint32_t step = 0; step < steps_; ++step) {
    if (context.cancelled()) return finish(Outcome::Cancelled("stopped at step " + std::to_string(step)));
    NavigationStepRecord record;
    record.index = step;
    LookOutcome look = LookForStep(context, &empty_maps, setup_.limits);
    if (look.failure) return finish(*look.failure);
    record.look_ms = look.ms;
    record.terrain_points = look.points_rover_m.size();
    record.textured = look.textured;
    const RoverStateSnapshot s = context.state->Snapshot();
    if (!Finite(s)) return finish(NoEstimate());
    record.estimate_before = s.T_world_rover;
    const Clock::time_point decide_start = Clock::now();
    TerrainView view;
    view.points_rover_m = std::move(look.points_rover_m);
    AddYardFence(services.yard(), s.T_world_rover, setup_.limits.yard_fence_inset_m, setup_.limits.yard_fence_height_m,
                 setup_.planning.reactive().lookahead_m() + 1.0, &view.points_rover_m);
    const StepDecision decision = avoider->Decide(view);
    record.decide_ms = MsSince(decide_start);
    record.decision = decision;
    result.set_last_decision(decision.why);
    result.set_oscillation_breaks(static_cast<std::uint32_t>(avoider->oscillation_breaks()));
    status.set_step(step);
    status.set_last_decision(std::string(ActionName(decision.action)) + ": " + decision.why);
    status.set_planned_heading_rad(WrapAngleRad(s.T_world_rover.yaw_rad + decision.desired_heading_rad));
    services.SetStatus(status);
    if (decision.action == StepDecision::Action::kStop || decision.action == StepDecision::Action::kArrived) {
      return finish(Outcome::Failed(proto::REASON_BLOCKED, "the avoider stopped the rover: " + decision.why));
    }
    StepResult driven;
    bool backed_up = false;
    if (decision.action == StepDecision::Action::kTurn && last_forward && setup_.limits.back_up_before_blocked_turns &&
        RockInsideTurn(*context.perception, *finder, s.T_world_rover, turn_radius_m)) {
      // The way back is the way the last forward step came: free.
      DriveInterface* drive = context.hardware->drive;
      driven.drive = drive->Backward(setup_.planning.reactive().step_m() / drive->NominalSpeedMPerS());
      context.state->ApplyOdometry(driven.drive);
      backed_up = true;
      status.set_last_decision("backward: a rock inside the turning circle; " + status.last_decision());
      services.SetStatus(status);
    } else {
      driven = DriveStep(context, decision);
    }
    last_forward = !backed_up && decision.action == StepDecision::Action::kForward;
    if (decision.action == StepDecision::Action::kForward) {
      result.set_forwards(result.forwards() + 1);
    } else if (!backed_up) {
      result.set_turns(result.turns() + 1);
    }
    RecordStep(context, step, driven, setup_.observer, &result, &record);
    if (auto failure = DriveFailure(driven, step)) return finish(*failure);
    context.report_progress(static_cast<double>(step + 1) / steps_);
  }
  return finish(Outcome::Completed(Format("roamed %.0f steps, %.2f m, %.0f oscillation break(s)", steps_,
                                          result.distance_m(), result.oscillation_breaks())));
}

// ---------------------------------------------------------------------------------------------
// the boundary

BehaviorOrRejection MakeNavigationBehavior(const proto::Command& command, const NavigationSetup& setup) {
  auto reject = [](proto::Reason reason, std::string message) {
    return BehaviorOrRejection{nullptr, reason, std::move(message)};
  };
  if (!setup.services) return reject(proto::REASON_INTERNAL, "navigation is not configured on this server");
  const NavigationRoutineLimits& limits = setup.limits;
  if (command.kind_case() == proto::Command::kRoam) {
    const std::uint32_t steps = command.roam().steps();
    if (steps == 0 || steps > limits.max_steps_limit) {
      return reject(proto::REASON_OUT_OF_RANGE,
                    Format("roam steps %.0f out of range: must be 1..%.0f", steps, limits.max_steps_limit));
    }
    return {std::make_unique<RoamBehavior>(steps, setup), proto::REASON_NONE, ""};
  }
  const proto::GoTo& g = command.goto_();
  if (!std::isfinite(g.x_m()) || !std::isfinite(g.y_m()) || !std::isfinite(g.tolerance_m())) {
    return reject(proto::REASON_OUT_OF_RANGE, "goto: the goal and the tolerance must be finite numbers");
  }
  if (g.tolerance_m() < 0.0 || g.tolerance_m() > limits.max_tolerance_m) {
    return reject(proto::REASON_OUT_OF_RANGE, Format("goto: tolerance %g m out of range: must be in (0, %g] m (0: %g m)",
                                                     g.tolerance_m(), limits.max_tolerance_m, limits.default_tolerance_m));
  }
  if (g.max_steps() > limits.max_steps_limit) {
    return reject(proto::REASON_OUT_OF_RANGE,
                  Format("goto: max_steps %.0f out of range: at most %.0f", g.max_steps(), limits.max_steps_limit));
  }
  NavigationSetup chosen = setup;
  if (g.planner() == proto::PLANNER_THESIS) {
    proto::PlanningOptions thesis = ThesisPlanningOptions();
    *thesis.mutable_rover() = setup.planning.rover();
    *thesis.mutable_map_obstacles() = setup.planning.map_obstacles();
    chosen.planning = thesis;
  }
  // The goal against the yard and the operator's obstacles now, so the operator hears at once.
  auto navigator = FlowNavigator::Create(chosen.planning.flow(), chosen.planning.rover());
  if (!navigator.ok()) return reject(proto::REASON_INTERNAL, "planner options: " + navigator.status().message());
  const YardBounds bounds = setup.services->yard();
  const Yard yard = ToYard(bounds);
  const Eigen::Vector2d goal(g.x_m(), g.y_m());
  navigator->SetYard(yard);
  navigator->SetGoal(goal, g.tolerance_m() > 0.0 ? g.tolerance_m() : limits.default_tolerance_m);
  navigator->SetObstacles(ToPlannerObstacles(setup.services->OperatorObstacles()));
  const double margin = chosen.planning.flow().yard_margin_m() > 0.0 ? chosen.planning.flow().yard_margin_m()
                                                                     : RoverRadiusM(chosen.planning.rover());
  if (!bounds.Contains(goal.x(), goal.y(), margin)) {
    return reject(proto::REASON_GOAL_OUTSIDE_YARD,
                  Format("goto: the goal (%g, %g) m is outside the yard", goal.x(), goal.y()) +
                      Format(" [0, %g] x [0, %g] m", bounds.size_x_m, bounds.size_y_m) +
                      Format(", or nearer its edge than the rover's radius (%.2f m)", margin));
  }
  if (Status s = navigator->CheckGoal(); !s.ok()) {
    return reject(ReasonForGoal(chosen.planning, yard, goal), "goto: " + s.message());
  }
  return {std::make_unique<GotoBehavior>(g, chosen), proto::REASON_NONE, ""};
}

}  // namespace rover
