#include "rover_server/planning/flow_navigator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>

#include "rover_server/planning/grid_astar.h"
#include "rover_server/planning/planning_options.h"

namespace rover {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Largest area of a merged body against the two it replaces.
constexpr double kMaxMergeAreaRatio = 1.6;
// The escape's path keeps this much more clear of the boundaries than the look-ahead needs, so
// that a heading within the deadband of the path's direction still steps clear; its grid.
constexpr double kEscapePlanMarginM = 0.06;
constexpr double kEscapeGridM = 0.05;

std::string Format(const char* fmt, double a, double b = 0.0, double c = 0.0) {
  char buf[200];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c);
  return buf;
}

// Outward unit normal of `o`'s outline family at p (the gradient of its level function).
Eigen::Vector2d OutwardNormal(const Obstacle& o, const Eigen::Vector2d& p) {
  Eigen::Vector2d d = p - o.center_m;
  if (o.shape == Obstacle::Shape::kEllipse) {
    const double c = std::cos(o.orientation_rad), s = std::sin(o.orientation_rad);
    const double u = c * d.x() + s * d.y(), v = -s * d.x() + c * d.y();
    const double gu = u / (o.semi_major_m * o.semi_major_m), gv = v / (o.semi_minor_m * o.semi_minor_m);
    d = {c * gu - s * gv, s * gu + c * gv};
  }
  if (d.squaredNorm() < 1e-18) return {1.0, 0.0};
  return d.normalized();
}

// Smallest t in [0, 1] at which the segment p + t (q - p) enters the outline of `o` (Level = 1
// from outside), or 2 when it does not. Exact: in the body frame the level is a quadratic in t.
double SegmentEntry(const Obstacle& o, const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  const double a = o.shape == Obstacle::Shape::kCircle ? o.radius_m : o.semi_major_m;
  const double b = o.shape == Obstacle::Shape::kCircle ? o.radius_m : o.semi_minor_m;
  const double c = std::cos(o.orientation_rad), s = std::sin(o.orientation_rad);
  const Eigen::Vector2d d0 = p - o.center_m, dd = q - p;
  const double x0 = (c * d0.x() + s * d0.y()) / a, y0 = (-s * d0.x() + c * d0.y()) / b;
  const double dx = (c * dd.x() + s * dd.y()) / a, dy = (-s * dd.x() + c * dd.y()) / b;
  const double A = dx * dx + dy * dy, B = 2.0 * (x0 * dx + y0 * dy), C = x0 * x0 + y0 * y0 - 1.0;
  if (C < 0.0) return 0.0;  // starts inside
  if (A < 1e-18) return 2.0;
  const double disc = B * B - 4.0 * A * C;
  if (disc < 0.0) return 2.0;
  const double t = (-B - std::sqrt(disc)) / (2.0 * A);
  return (t >= 0.0 && t <= 1.0) ? t : 2.0;
}

}  // namespace

StatusOr<FlowNavigator> FlowNavigator::Create(const proto::FlowPlannerOptions& options,
                                              const proto::PlanningRoverGeometry& rover) {
  proto::PlanningOptions all = DefaultPlanningOptions();
  *all.mutable_flow() = options;
  *all.mutable_rover() = rover;
  if (Status s = ValidatePlanningOptions(all); !s.ok()) return s;
  return FlowNavigator(options, RoverRadiusM(rover));
}

FlowNavigator::FlowNavigator(const proto::FlowPlannerOptions& options, double rover_radius_m)
    : options_(options), rover_radius_m_(rover_radius_m), tolerance_m_(options.goal_tolerance_m()) {}

void FlowNavigator::SetGoal(const Eigen::Vector2d& goal_m, double tolerance_m) {
  goal_m_ = goal_m;
  grown_valid_ = merged_valid_ = false;
  tolerance_m_ = (std::isfinite(tolerance_m) && tolerance_m > 0.0) ? tolerance_m : options_.goal_tolerance_m();
}

void FlowNavigator::ResetHistory() {
  history_.clear();
  history_goal_distance_.clear();
  escaping_ = false;
  escape_forward_steps_ = 0;
  escape_budget_ = 0;
  escape_path_.clear();
  consecutive_turns_ = 0;
  last_blocked_ = false;
  gave_up_ = false;
  escape_cause_ = "";
  counters_ = Counters();
}

double FlowNavigator::YardMarginM() const {
  return options_.yard_margin_m() > 0.0 ? options_.yard_margin_m() : rover_radius_m_;
}

Status FlowNavigator::CheckGoal() const {
  if (!goal_m_.allFinite()) return Status::Error("no goal: the goal is not set or not finite");
  if (!yard_.IsValid()) return Status::Error("the yard's bounds are not valid");
  if (!yard_.Contains(goal_m_)) {
    return Status::Error(Format("goal outside the yard: (%.2f, %.2f) m is not in the yard", goal_m_.x(), goal_m_.y()));
  }
  const double margin = rover_radius_m_ + options_.clearance_m();
  for (const Obstacle& o : obstacles_) {
    if (!o.IsValid()) continue;
    if (o.SignedDistance(goal_m_) < margin) {
      return Status::Error(Format("goal inside an obstacle: (%.2f, %.2f) m is within the rover's reach of obstacle %.0f",
                                  goal_m_.x(), goal_m_.y(), static_cast<double>(o.id)));
    }
  }
  return Status::Ok();
}

void FlowNavigator::BuildField(const Eigen::Vector2d& rover_m, double growth_m) {
  // The grown outlines depend on the obstacles, the goal and the growth only: kept while those
  // stay (the growth in whole millimetres), so a decision costs the merges and the queries.
  growth_m = std::ceil(growth_m * 1000.0) / 1000.0;
  if (!grown_valid_ || growth_m != grown_growth_m_) {
    const double base = rover_radius_m_ + options_.clearance_m();
    grown_safety_.clear();
    grown_flow_.clear();
    for (const Obstacle& o : obstacles_) {
      if (!o.IsValid()) continue;
      // Expanding obstacles never swallow the goal: the growth shrinks where it would.
      double grow = growth_m;
      Obstacle safe = Grown(o, base + grow);
      for (int i = 0; i < 6 && grow > 0.0 && safe.Contains(goal_m_); ++i) {
        grow *= 0.5;
        safe = Grown(o, base + grow);
      }
      if (safe.Contains(goal_m_)) safe = Grown(o, base);
      grown_safety_.push_back(safe);
      Obstacle body = Grown(safe, options_.flow_margin_m());
      if (body.Contains(goal_m_)) body = safe;  // a goal beside a rock: the flow must still end there
      grown_flow_.push_back(body);
    }
    grown_valid_ = true;
    grown_growth_m_ = growth_m;
    merged_valid_ = false;
  }
  safety_ = grown_safety_;
  // The merged bodies are kept as well while they did not have to spare the rover and it stays
  // outside them (the merges depend on the rover's position only through that).
  if (merged_valid_ && merged_growth_m_ == growth_m) {
    bool outside = true;
    for (const Obstacle& b : merged_flow_) outside = outside && !b.Contains(rover_m);
    if (outside) {
      field_ = PotentialFlow(goal_m_, merged_flow_);
      return;
    }
  }
  bool spared_rover = false;
  std::vector<Obstacle> flow = grown_flow_;
  if (options_.merge_overlapping()) {
    // Merge until no two bodies overlap: each body absorbs the later ones it overlaps, checked
    // again against all of them whenever it grew.
    auto area = [](const Obstacle& o) {
      return o.shape == Obstacle::Shape::kCircle ? o.radius_m * o.radius_m : o.semi_major_m * o.semi_minor_m;
    };
    for (std::size_t i = 0; i < flow.size(); ++i) {
      for (std::size_t j = i + 1; j < flow.size(); ++j) {
        if (!Overlap(flow[i], flow[j])) continue;
        Obstacle both = EnclosingObstacle(flow[i], flow[j]);
        // Nor may it swallow the goal or the rover (inside a body the field means nothing), or
        // close far more ground than the two bodies hold (two rocks a rover's width apart across
        // a long diagonal): those are left to the escape.
        if (both.Contains(goal_m_)) continue;
        if (both.Contains(rover_m)) {
          spared_rover = true;
          continue;
        }
        if (area(both) > kMaxMergeAreaRatio * (area(flow[i]) + area(flow[j]))) continue;
        flow[i] = both;
        flow.erase(flow.begin() + static_cast<std::ptrdiff_t>(j));
        ++counters_.merges;
        j = i;  // the grown body against every later one again
      }
    }
  }
  merged_valid_ = !spared_rover;
  merged_growth_m_ = growth_m;
  merged_flow_ = flow;
  field_ = PotentialFlow(goal_m_, std::move(flow));
}

double FlowNavigator::DesiredHeading(const Eigen::Vector2d& p, double* speed_fraction) const {
  const Eigen::Vector2d v = field_.Velocity(p);
  *speed_fraction = v.norm() / field_.speed();
  if (options_.lookahead_intercept()) {
    // Inside a flow body (its margin band, or a merged body): the analytic field is meaningless
    // there; go round the outline toward the goal and outward.
    const int inside = field_.BodyContaining(p);
    if (inside >= 0) {
      // Inside a flow body (its margin band): the analytic field means nothing here. Take the
      // flow on the outline where the ray from the body's centre leaves it (tangent there, so the
      // same way the flow outside goes), pushed outward.
      const Obstacle& body = field_.bodies()[inside];
      const double level = std::max(body.Level(p), 1e-6);
      const Eigen::Vector2d out = body.center_m + (p - body.center_m) / std::sqrt(level) * 1.001;
      const Eigen::Vector2d n = OutwardNormal(body, p);
      Eigen::Vector2d v_out = field_.Velocity(out);
      if (v_out.norm() < 1e-9) v_out = Eigen::Vector2d(-n.y(), n.x());
      const Eigen::Vector2d dir = v_out.normalized() + 0.5 * n;
      *speed_fraction = std::max(*speed_fraction, v_out.norm() / field_.speed());
      return std::atan2(dir.y(), dir.x());
    }
    // Fig. 3.16(b): aim at where the streamline is one step ahead (the intercept), not along its
    // local tangent.
    const std::vector<Eigen::Vector2d> line = field_.Streamline(p, options_.step_m() / 4.0, options_.step_m());
    if (line.size() >= 2) {
      const Eigen::Vector2d d = line.back() - p;
      if (d.norm() > 1e-6) return std::atan2(d.y(), d.x());
    }
  }
  if (v.norm() < 1e-12) {
    const Eigen::Vector2d g = goal_m_ - p;
    return std::atan2(g.y(), g.x());
  }
  return std::atan2(v.y(), v.x());
}

bool FlowNavigator::StepIsSafe(const Eigen::Vector2d& p, double heading_rad, double length_m) const {
  const Eigen::Vector2d q = p + length_m * Eigen::Vector2d(std::cos(heading_rad), std::sin(heading_rad));
  if (!yard_.Contains(q, YardMarginM()) && yard_.Contains(p, YardMarginM())) return false;
  for (const Obstacle& s : safety_) {
    // A rover already inside a boundary (the estimate jumped) may still step out of it.
    if (s.Contains(p)) {
      if (s.Level(q) < s.Level(p)) return false;
      continue;
    }
    if (SegmentEntry(s, p, q) <= 1.0) return false;
  }
  return true;
}

double FlowNavigator::SafeStepLength(const Eigen::Vector2d& p, double heading_rad, double want_m) const {
  if (StepIsSafe(p, heading_rad, want_m)) return want_m;
  // Bisect the longest safe length (the unsafe set along a ray from outside is an interval's end).
  double lo = 0.0, hi = want_m;
  for (int i = 0; i < 12; ++i) {
    const double mid = 0.5 * (lo + hi);
    (StepIsSafe(p, heading_rad, mid) ? lo : hi) = mid;
  }
  return lo;
}

double FlowNavigator::EscapeHeading(const Eigen::Vector2d& p, double speed_fraction, bool blocked) {
  const double goal_distance = (goal_m_ - p).norm();
  if (!escaping_) {
    const char* cause = nullptr;
    if (speed_fraction < options_.stagnation_speed_fraction()) cause = "stagnation";
    if (blocked) cause = "the flow's step is blocked";
    // Back near where it stood two or more forward steps ago (within the window), no nearer the
    // goal: a cycle of any period up to the window.
    for (std::size_t lag = 2; lag <= history_.size(); ++lag) {
      const std::size_t k = history_.size() - lag;
      if ((history_[k] - p).norm() < options_.cycle_radius_m() &&
          goal_distance > history_goal_distance_[k] - options_.cycle_radius_m()) {
        cause = "a cycle";
        break;
      }
    }
    if (consecutive_turns_ >= static_cast<int>(std::ceil(360.0 / options_.turn_step_deg()))) cause = "turning in place";
    if (cause == nullptr) return kNaN;
    escape_cause_ = cause;
    if (!PlanEscape(p)) return kNaN;
    escaping_ = true;
    escape_forward_steps_ = 0;
    escape_budget_ = escape_budget_ == 0 ? static_cast<int>(options_.escape_steps()) : 2 * escape_budget_;
    history_.clear();
    history_goal_distance_.clear();
    ++counters_.escapes;
  } else if (consecutive_turns_ >= static_cast<int>(std::ceil(360.0 / options_.turn_step_deg()))) {
    // Turning in place within an escape: plan again from here.
    consecutive_turns_ = 0;
    if (!PlanEscape(p)) return kNaN;
  } else if (escape_forward_steps_ >= escape_budget_) {
    // Back to the flow; a trap that catches the rover again gets an escape twice as long.
    escaping_ = false;
    history_.clear();
    history_goal_distance_.clear();
    return kNaN;
  }
  // The farthest point of the path in a straight free line from here, never one before the
  // point aimed at last (the escape goes forward along its path).
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t k = escape_path_.size(); k-- > escape_index_;) {
      // A point nearer than two shortest steps is passed already (stepping at it overshoots).
      if (k + 1 < escape_path_.size() && (escape_path_[k] - p).norm() < 2.0 * options_.min_step_m()) continue;
      if ((escape_path_[k] - p).norm() < 1e-3) continue;
      // Seen against the boundaries themselves: the rover may stand inside the planning margin.
      if (SegmentIsFree(safety_, p, escape_path_[k])) {
        escape_index_ = k;
        const Eigen::Vector2d d = escape_path_[k] - p;
        // Not past the point aimed at: beyond a corner of the path the boundary comes close.
        step_limit_m_ = std::max(d.norm(), options_.min_step_m());
        return std::atan2(d.y(), d.x());
      }
    }
    // Drifted off the path (a shortened step, slip): plan again from here.
    if (pass == 0 && !PlanEscape(p)) return kNaN;
  }
  const Eigen::Vector2d g = goal_m_ - p;
  return std::atan2(g.y(), g.x());
}

bool FlowNavigator::PlanEscape(const Eigen::Vector2d& p) {
  escape_safety_.clear();
  for (const Obstacle& s : safety_) escape_safety_.push_back(Grown(s, kEscapePlanMarginM));
  GridPath path = PlanGridPath(yard_, escape_safety_, p, goal_m_, kEscapeGridM, YardMarginM() + kEscapePlanMarginM);
  if (!path.found) {
    // Too tight with the planning margin: plan on the boundaries themselves.
    escape_safety_ = safety_;
    path = PlanGridPath(yard_, escape_safety_, p, goal_m_, kEscapeGridM, YardMarginM());
  }
  if (!path.found) {
    gave_up_ = true;
    return false;
  }
  escape_path_ = ShortcutPath(escape_safety_, path.points_m);
  escape_index_ = 0;
  return true;
}

StepDecision FlowNavigator::AlignOrStep(const Pose2& estimate, double desired_rad, const char* what) {
  const Eigen::Vector2d p(estimate.x_m, estimate.y_m);
  const double err = WrapAngleRad(desired_rad - estimate.yaw_rad);
  const double deadband = DegToRad(options_.heading_deadband_deg());
  const double turn = DegToRad(options_.turn_step_deg());
  StepDecision d;
  if (std::abs(err) > deadband) {
    d = StepDecision::Turn(err > 0 ? turn : -turn,
                           std::string("align with the ") + what + Format(": heading error %.1f deg", RadToDeg(err)));
  } else {
    double length = options_.step_m();
    if (options_.lookahead_intercept()) {
      length = std::min({length, step_limit_m_, std::max((goal_m_ - p).norm(), options_.min_step_m())});
      const double safe = SafeStepLength(p, estimate.yaw_rad, length);
      if (safe < options_.min_step_m() && std::abs(err) > 1e-6 &&
          SafeStepLength(p, desired_rad, options_.min_step_m()) >= options_.min_step_m()) {
        // Blocked within the deadband, free on the desired heading exactly: turn by the error
        // itself (the finer rotation fig. 3.16's discussion asks for).
        d = StepDecision::Turn(err, std::string("look-ahead: align exactly with the ") + what +
                                        Format(" (%.1f deg) to step clear", RadToDeg(err)));
        d.desired_heading_rad = desired_rad;
        d.heading_error_rad = err;
        ++counters_.blocked;
        ++consecutive_turns_;
        return d;
      }
      if (safe < options_.min_step_m()) {
        // Blocked ahead: turn to the side with the longer safe step (the desired side on a tie).
        ++counters_.blocked;
        const double left = SafeStepLength(p, estimate.yaw_rad + turn, options_.step_m());
        const double right = SafeStepLength(p, estimate.yaw_rad - turn, options_.step_m());
        double sign = err >= 0 ? 1.0 : -1.0;
        if (std::abs(left - right) > 1e-3) sign = left > right ? 1.0 : -1.0;
        d = StepDecision::Turn(sign * turn, "");
        d.why = std::string("look-ahead: a step along the ") + what + " would enter a boundary; turn";
        d.desired_heading_rad = desired_rad;
        d.heading_error_rad = err;
        ++consecutive_turns_;
        return d;
      }
      if (safe < length) ++counters_.shortened;
      length = safe;
    }
    d = StepDecision::Forward(length, std::string("follow the ") + what + Format(": step %.2f m", length));
  }
  d.desired_heading_rad = desired_rad;
  d.heading_error_rad = err;
  if (d.action == StepDecision::Action::kTurn) {
    ++consecutive_turns_;
  } else {
    consecutive_turns_ = 0;
  }
  return d;
}

StepDecision FlowNavigator::Decide(const Pose2& estimate, const Eigen::Matrix3d& covariance_xy_yaw) {
  ++counters_.decisions;
  if (!estimate.IsFinite()) return StepDecision::Stop("the pose estimate is not finite", true);
  if (!covariance_xy_yaw.allFinite()) return StepDecision::Stop("the estimate's covariance is not finite", true);
  if (Status s = CheckGoal(); !s.ok()) return StepDecision::Stop(s.message(), true);
  const Eigen::Vector2d p(estimate.x_m, estimate.y_m);
  const double goal_distance = (goal_m_ - p).norm();
  if (goal_distance <= tolerance_m_) {
    return StepDecision::Arrived(Format("within %.2f m of the goal (%.2f m off)", tolerance_m_, goal_distance));
  }
  double growth = 0.0;
  if (options_.grow_with_uncertainty()) {
    const Eigen::Matrix2d Pxy = 0.5 * (covariance_xy_yaw.topLeftCorner<2, 2>() +
                                       covariance_xy_yaw.topLeftCorner<2, 2>().transpose());
    const double lmax = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(Pxy, Eigen::EigenvaluesOnly).eigenvalues()(1);
    growth = std::min(options_.uncertainty_sigmas() * std::sqrt(std::max(lmax, 0.0)),
                      options_.max_uncertainty_growth_m());
  }
  counters_.growth_m = growth;
  BuildField(p, growth);

  step_limit_m_ = std::numeric_limits<double>::infinity();
  double speed_fraction = 1.0;
  double desired = DesiredHeading(p, &speed_fraction);
  const char* what = options_.lookahead_intercept() ? "streamline's intercept" : "streamline";
  if (options_.lookahead_intercept()) ++counters_.intercepts;
  if (options_.escape_stagnation()) {
    const bool blocked = options_.lookahead_intercept() &&
                         SafeStepLength(p, desired, options_.step_m()) < options_.min_step_m();
    const double escape = EscapeHeading(p, speed_fraction, blocked);
    if (gave_up_) {
      return StepDecision::Stop(std::string("no progress: ") + escape_cause_ +
                                    ", and no path to the goal around the known obstacles", false);
    }
    if (std::isfinite(escape)) {
      desired = escape;
      what = "escape path";
    }
  }
  if (options_.lookahead_intercept()) {
    // Inside a safety boundary (a slipped step, a jump of the estimate): out first, along the
    // outward normal of the deepest one; nothing else steps safely from there.
    int deepest = -1;
    double lowest = 1.0;
    for (std::size_t i = 0; i < safety_.size(); ++i) {
      const double level = safety_[i].Level(p);
      if (level < lowest) lowest = level, deepest = static_cast<int>(i);
    }
    if (deepest >= 0) {
      const Eigen::Vector2d n = OutwardNormal(safety_[deepest], p);
      desired = std::atan2(n.y(), n.x());
      what = "way out of a boundary";
    }
  }
  StepDecision d = AlignOrStep(estimate, desired, what);
  if (d.action == StepDecision::Action::kForward) {
    history_.push_back(p);
    history_goal_distance_.push_back(goal_distance);
    while (history_.size() > options_.cycle_window_steps() + 1) {
      history_.pop_front();
      history_goal_distance_.pop_front();
    }
    if (escaping_) ++escape_forward_steps_;
  }
  return d;
}

}  // namespace rover
