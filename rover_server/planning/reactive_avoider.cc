#include "rover_server/planning/reactive_avoider.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "common/geometry/pose2.h"
#include "rover_server/planning/planning_options.h"

namespace rover {
namespace {

std::string Format(const char* fmt, double a, double b = 0.0, double c = 0.0) {
  char buf[200];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c);
  return buf;
}

}  // namespace

GroundCoverage::GroundCoverage(double cell, double x_min, double x_max, double y_min, double y_max, Cell fill)
    : cell_m(cell), x_min_m(x_min), y_min_m(y_min) {
  if (cell > 0.0 && x_max > x_min && y_max > y_min) {
    cols = static_cast<int>(std::ceil((x_max - x_min) / cell));
    rows = static_cast<int>(std::ceil((y_max - y_min) / cell));
    cells.assign(static_cast<std::size_t>(cols) * rows, fill);
  }
}

GroundCoverage::Cell GroundCoverage::At(double x_m, double y_m) const {
  if (cells.empty() || !std::isfinite(x_m) || !std::isfinite(y_m)) return Cell::kNotInView;
  const int i = static_cast<int>(std::floor((x_m - x_min_m) / cell_m));
  const int j = static_cast<int>(std::floor((y_m - y_min_m) / cell_m));
  if (i < 0 || j < 0 || i >= cols || j >= rows) return Cell::kNotInView;
  return cells[static_cast<std::size_t>(j) * cols + i];
}

void GroundCoverage::Set(double x_m, double y_m, Cell cell) {
  if (cells.empty() || !std::isfinite(x_m) || !std::isfinite(y_m)) return;
  const int i = static_cast<int>(std::floor((x_m - x_min_m) / cell_m));
  const int j = static_cast<int>(std::floor((y_m - y_min_m) / cell_m));
  if (i < 0 || j < 0 || i >= cols || j >= rows) return;
  cells[static_cast<std::size_t>(j) * cols + i] = cell;
}

StatusOr<ReactiveAvoider> ReactiveAvoider::Create(const proto::ReactiveAvoiderOptions& options,
                                                  const proto::PlanningRoverGeometry& rover) {
  proto::PlanningOptions all = DefaultPlanningOptions();
  *all.mutable_reactive() = options;
  *all.mutable_rover() = rover;
  if (Status s = ValidatePlanningOptions(all); !s.ok()) return s;
  const double ignore = options.ignore_below_m() > 0.0 ? options.ignore_below_m() : rover.wheel_radius_m();
  ReactiveAvoider avoider(options, 0.5 * rover.frontal_width_m() + options.side_margin_m(), ignore);
  avoider.front_m_ = 0.5 * rover.length_m();
  return avoider;
}

ReactiveAvoider::ReactiveAvoider(const proto::ReactiveAvoiderOptions& options, double half_width_m,
                                 double ignore_below_m)
    : options_(options), half_width_m_(half_width_m), ignore_below_m_(ignore_below_m) {
  for (double deg : CandidateHeadingsDeg(options_)) headings_rad_.push_back(DegToRad(deg));
}

void ReactiveAvoider::Reset() {
  history_.clear();
  history_turn_rad_.clear();
  oscillation_breaks_ = 0;
  scores_.clear();
}

bool ReactiveAvoider::InBox(double x_m, double y_m, double heading_rad) const {
  return InBoxOf(x_m, y_m, heading_rad, front_m_ + options_.lookahead_m());
}

bool ReactiveAvoider::InBoxOf(double x_m, double y_m, double heading_rad, double length_m) const {
  // The box starts at the body centre: at a turned heading it holds what the turned rover's body
  // would sweep as well as what lies ahead of it.
  const double c = std::cos(heading_rad), s = std::sin(heading_rad);
  const double u = c * x_m + s * y_m, v = -s * x_m + c * y_m;
  return u >= 0.0 && u <= length_m && std::abs(v) <= half_width_m_;
}

ReactiveAvoider::HeadingScore ReactiveAvoider::Score(const TerrainView& view, double heading_rad,
                                                     double length_m) const {
  HeadingScore score;
  score.heading_rad = heading_rad;
  const float c = static_cast<float>(std::cos(heading_rad)), s = static_cast<float>(std::sin(heading_rad));
  const float length = static_cast<float>(length_m), half = static_cast<float>(half_width_m_);
  const float high = static_cast<float>(ignore_below_m_), low = static_cast<float>(-options_.pit_depth_m());
  const bool pits = options_.detect_pits();
  for (const Eigen::Vector3f& p : hazards_) {
    const float u = c * p.x() + s * p.y(), v = -s * p.x() + c * p.y();
    if (!(u >= 0.f && u <= length && std::abs(v) <= half)) continue;
    if (p.z() > high) {
      ++score.obstacle_points;
    } else if (pits && p.z() < low) {
      ++score.pit_points;
    }
  }
  if (pits && !view.coverage.empty()) {
    const GroundCoverage& g = view.coverage;
    for (int j = 0; j < g.rows; ++j) {
      for (int i = 0; i < g.cols; ++i) {
        if (g.cells[static_cast<std::size_t>(j) * g.cols + i] != GroundCoverage::Cell::kNoReturn) continue;
        const float x = static_cast<float>(g.x_min_m + (i + 0.5) * g.cell_m);
        const float y = static_cast<float>(g.y_min_m + (j + 0.5) * g.cell_m);
        const float u = c * x + s * y, v = -s * x + c * y;
        if (u >= 0.f && u <= length && std::abs(v) <= half) ++score.no_return_cells;
      }
    }
  }
  score.hazard = score.obstacle_points + score.pit_points + options_.unseen_cell_weight() * score.no_return_cells;
  return score;
}

bool ReactiveAvoider::Oscillating() const {
  // The newest oscillation_reversals motions are all turns, alternating in sign.
  const std::size_t n = options_.oscillation_reversals();
  if (history_.size() < n) return false;
  for (std::size_t k = history_.size() - n; k < history_.size(); ++k) {
    if (history_[k] != StepDecision::Action::kTurn) return false;
    if (k > history_.size() - n && (history_turn_rad_[k] > 0) == (history_turn_rad_[k - 1] > 0)) return false;
  }
  return true;
}

void ReactiveAvoider::Remember(const StepDecision& decision) {
  history_.push_back(decision.action);
  history_turn_rad_.push_back(decision.turn_rad);
  while (history_.size() > options_.history_length()) {
    history_.pop_front();
    history_turn_rad_.pop_front();
  }
}

StepDecision ReactiveAvoider::Decide(const TerrainView& view) {
  const double box_length = front_m_ + options_.lookahead_m();
  // Only points that can count, and only once: high ones, low ones (pits), within the box's reach.
  // Non-finite points fail every comparison and are left out.
  hazards_.clear();
  const float reach2 = static_cast<float>(box_length * box_length + half_width_m_ * half_width_m_);
  const float high = static_cast<float>(ignore_below_m_), low = static_cast<float>(-options_.pit_depth_m());
  for (const Eigen::Vector3f& p : view.points_rover_m) {
    if (!(p.x() * p.x() + p.y() * p.y() <= reach2)) continue;
    if (p.z() > high || (options_.detect_pits() && p.z() < low)) hazards_.push_back(p);
  }
  scores_.clear();
  for (double h : headings_rad_) scores_.push_back(Score(view, h, box_length));
  // Fewest hazards, then least turn, then the side turned last (fewer reversals), then left.
  const double last_turn = history_turn_rad_.empty() ? 0.0 : history_turn_rad_.back();
  const HeadingScore* best = &scores_.front();
  for (const HeadingScore& s : scores_) {
    if (s.hazard < best->hazard - 1e-9) {
      best = &s;
    } else if (std::abs(s.hazard - best->hazard) <= 1e-9) {
      const double a = std::abs(s.heading_rad), b = std::abs(best->heading_rad);
      if (a < b - 1e-9) {
        best = &s;
      } else if (std::abs(a - b) <= 1e-9 && s.heading_rad != best->heading_rad) {
        const double prefer = last_turn != 0.0 ? last_turn : 1.0;
        if (s.heading_rad * prefer > 0) best = &s;
      }
    }
  }
  const double turn = DegToRad(options_.turn_step_deg());
  StepDecision d;
  if (Oscillating()) {
    // Break it in the direction of the run's first turn.
    const double first = history_turn_rad_[history_turn_rad_.size() - options_.oscillation_reversals()];
    const double brk = DegToRad(options_.oscillation_break_deg());
    d = StepDecision::Turn(first > 0 ? brk : -brk,
                           Format("oscillation: %.0f alternating turns, break with %.0f deg",
                                  options_.oscillation_reversals(), RadToDeg(first > 0 ? brk : -brk)));
    ++oscillation_breaks_;
  } else if (std::abs(best->heading_rad) < DegToRad(options_.forward_deadband_deg())) {
    // Never step into a hazard right ahead, even when every heading is as bad: the stretch the
    // step itself covers (the body plus one step) must be clear, else turn.
    const HeadingScore near = Score(view, best->heading_rad, front_m_ + options_.step_m() + 0.05);
    if (near.hazard > 0.0) {
      const HeadingScore left = Score(view, turn, box_length), right = Score(view, -turn, box_length);
      const double sign = left.hazard <= right.hazard ? 1.0 : -1.0;
      d = StepDecision::Turn(sign * turn, Format("hazard within one step ahead (%.0f): turn", near.hazard));
    } else {
      d = StepDecision::Forward(options_.step_m(),
                                Format("heading %.0f deg has %.0f hazards: forward", RadToDeg(best->heading_rad),
                                       best->hazard));
    }
  } else {
    d = StepDecision::Turn(best->heading_rad > 0 ? turn : -turn,
                           Format("heading %.0f deg has the fewest hazards (%.0f): turn toward it",
                                  RadToDeg(best->heading_rad), best->hazard));
  }
  d.desired_heading_rad = best->heading_rad;
  d.heading_error_rad = best->heading_rad;
  Remember(d);
  return d;
}

}  // namespace rover
