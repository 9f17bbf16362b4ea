#pragma once

#include <deque>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/planning.pb.h"
#include "rover_server/planning/obstacle.h"
#include "rover_server/planning/potential_flow.h"
#include "rover_server/planning/step_decision.h"

namespace rover {

// Potential-flow navigation to a goal (thesis 3.4.1), one bang-bang step a call: from the
// estimate, build the field around the obstacles' safety boundaries, align the heading with the
// streamline within heading_deadband_deg by turn_step_deg turns, else step step_m forward.
// FlowPlannerOptions switches on the improvements (look-ahead intercept, expanding obstacles,
// merged overlaps, an escape along a grid A* path where the flow stagnates, cycles or is blocked). Refusals come back as kStop with refusal = true and the
// reason: the goal inside an obstacle, the goal outside the yard, a non-finite estimate or
// covariance. Keeps a short history of positions (cycle detection) between calls: call
// ResetHistory() when a new run starts. Not thread-safe; one instance per routine.
class FlowNavigator {
 public:
  static StatusOr<FlowNavigator> Create(const proto::FlowPlannerOptions& options,
                                        const proto::PlanningRoverGeometry& rover);

  // The goal in the world frame and the arrival radius (<= 0: options' goal_tolerance_m).
  void SetGoal(const Eigen::Vector2d& goal_m, double tolerance_m = 0.0);
  void SetYard(const Yard& yard) { yard_ = yard; }
  // The obstacles' physical outlines, world frame (operator's and the maps', already merged).
  // May change between calls: the field is rebuilt at every decision (a dynamic environment).
  void SetObstacles(std::vector<Obstacle> obstacles) {
    obstacles_ = std::move(obstacles);
    grown_valid_ = merged_valid_ = false;
  }
  void ResetHistory();

  // Why the goal cannot be planned for (inside an obstacle's safety boundary, outside the yard,
  // not finite, no goal), or Ok: what a routine checks before it starts.
  Status CheckGoal() const;

  // One step from the estimate T_world_rover and its covariance over (x, y, yaw) in m², rad².
  StepDecision Decide(const Pose2& estimate, const Eigen::Matrix3d& covariance_xy_yaw);

  // The field and the boundaries of the latest decision (bodies as modelled: grown, merged), for
  // the console's streamlines and for tests.
  const PotentialFlow& field() const { return field_; }
  const std::vector<Obstacle>& safety_boundaries() const { return safety_; }
  double rover_radius_m() const { return rover_radius_m_; }
  double tolerance_m() const { return tolerance_m_; }
  const Eigen::Vector2d& goal_m() const { return goal_m_; }
  const proto::FlowPlannerOptions& options() const { return options_; }

  // What the improvements did since the last ResetHistory(), for reports.
  struct Counters {
    int decisions = 0;
    int intercepts = 0;   // steps aimed at the look-ahead intercept instead of the local streamline
    int shortened = 0;    // steps shortened to stay out of a boundary or the yard's edge
    int blocked = 0;      // steps refused by the look-ahead (turned instead)
    int merges = 0;       // bodies merged into an enclosing one
    int escapes = 0;      // escapes (boundary following) started
    double growth_m = 0;  // the latest uncertainty growth
  };
  const Counters& counters() const { return counters_; }

 private:
  FlowNavigator(const proto::FlowPlannerOptions& options, double rover_radius_m);

  // Builds safety_ and field_ for this decision.
  void BuildField(const Eigen::Vector2d& rover_m, double growth_m);
  // The heading the rover should take from p (world, rad), and the flow speed fraction there.
  double DesiredHeading(const Eigen::Vector2d& p, double* speed_fraction) const;
  // Longest step <= want_m along `heading` from p that stays out of safety_ and inside the yard.
  double SafeStepLength(const Eigen::Vector2d& p, double heading_rad, double want_m) const;
  bool StepIsSafe(const Eigen::Vector2d& p, double heading_rad, double length_m) const;
  // Starts, continues or ends an escape (boundary following); returns the escape heading, NaN
  // when the rover follows the flow. `blocked`: the flow's step was refused by the look-ahead.
  double EscapeHeading(const Eigen::Vector2d& p, double speed_fraction, bool blocked);
  // Plans the escape's path (grid A* round the boundaries) from p; false when there is none.
  bool PlanEscape(const Eigen::Vector2d& p);
  StepDecision AlignOrStep(const Pose2& estimate, double desired_rad, const char* what);
  double YardMarginM() const;

  proto::FlowPlannerOptions options_;
  double rover_radius_m_;
  Eigen::Vector2d goal_m_ = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  double tolerance_m_ = 0.0;
  Yard yard_;
  std::vector<Obstacle> obstacles_;
  std::vector<Obstacle> safety_;  // physical outlines grown by the rover, clearance, uncertainty
  // The grown outlines before any merge, for grown_growth_m_ (valid until the obstacles or the
  // goal change).
  bool grown_valid_ = false;
  double grown_growth_m_ = 0.0;
  std::vector<Obstacle> grown_safety_, grown_flow_;
  // The flow's bodies after the merges, while valid (see BuildField).
  bool merged_valid_ = false;
  double merged_growth_m_ = 0.0;
  std::vector<Obstacle> merged_flow_;
  PotentialFlow field_;
  std::deque<Eigen::Vector2d> history_;  // positions at past decisions, newest last
  std::deque<double> history_goal_distance_;
  bool escaping_ = false;
  int escape_forward_steps_ = 0;    // forward steps in this escape
  int escape_budget_ = 0;           // forward steps this escape may take (doubles each time)
  std::vector<Eigen::Vector2d> escape_path_;  // the grid path, shortcut, to the goal
  std::size_t escape_index_ = 0;              // the path point aimed at last
  double step_limit_m_ = 0.0;                 // this decision's longest step (the escape's target)
  std::vector<Obstacle> escape_safety_;       // the boundaries it was planned round
  int consecutive_turns_ = 0;       // turns since the last forward step
  bool last_blocked_ = false;       // the previous decision's step was refused by the look-ahead
  bool gave_up_ = false;            // both sides followed without progress: every decision stops
  const char* escape_cause_ = "";
  Counters counters_;
};

}  // namespace rover
