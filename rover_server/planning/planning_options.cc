#include "rover_server/planning/planning_options.h"

#include <cmath>
#include <string>
#include <vector>

namespace rover {
namespace {

Status Need(bool ok, const std::string& what) { return ok ? Status::Ok() : Status::Error("planning options: " + what); }

bool Finite(double x) { return std::isfinite(x); }

}  // namespace

proto::PlanningOptions DefaultPlanningOptions() {
  proto::PlanningOptions o;
  // SimBodyGeometry's defaults (proto/sim_physics.proto): the rover as the drive's collision model
  // sees it.
  auto* rover = o.mutable_rover();
  rover->set_wheel_radius_m(0.065);
  rover->set_frontal_width_m(0.46);
  rover->set_length_m(0.63);

  auto* r = o.mutable_reactive();
  r->set_lookahead_m(1.5);
  r->set_heading_span_deg(90.0);
  r->set_heading_step_deg(10.0);
  r->set_forward_deadband_deg(5.0);
  r->set_step_m(0.20);
  r->set_turn_step_deg(10.0);
  r->set_ignore_below_m(0.0);  // the wheel radius: half a wheel height
  r->set_history_length(8);
  r->set_oscillation_reversals(3);
  r->set_oscillation_break_deg(20.0);
  r->set_detect_pits(true);
  r->set_pit_depth_m(0.05);
  r->set_unseen_cell_weight(5.0);
  // 10 cm each side of the frontal width: the turns in place that follow sweep the rover's corners
  // past the box (eval roaming, docs/navigation.md).
  r->set_side_margin_m(0.10);

  auto* f = o.mutable_flow();
  f->set_heading_deadband_deg(5.0);
  f->set_turn_step_deg(10.0);
  f->set_step_m(0.20);
  f->set_goal_tolerance_m(0.3);
  f->set_clearance_m(0.05);
  f->set_flow_margin_m(0.10);
  f->set_yard_margin_m(0.0);
  f->set_lookahead_intercept(true);
  f->set_min_step_m(0.05);
  f->set_grow_with_uncertainty(true);
  f->set_uncertainty_sigmas(2.0);
  f->set_max_uncertainty_growth_m(0.25);
  f->set_merge_overlapping(true);
  f->set_escape_stagnation(true);
  f->set_stagnation_speed_fraction(0.05);
  f->set_cycle_window_steps(16);
  f->set_cycle_radius_m(0.10);
  f->set_escape_steps(8);

  auto* m = o.mutable_map_obstacles();
  m->set_cell_m(0.05);
  m->set_min_height_m(0.0);  // the wheel radius
  m->set_ground_window_m(0.8);
  m->set_ground_percentile(0.2);
  m->set_min_cells(2);
  m->set_min_points_per_cell(1);
  m->set_max_range_m(0.0);
  m->set_same_obstacle_m(0.1);
  m->set_ellipse_ratio(1.5);
  m->set_outline_margin_m(0.025);
  return o;
}

proto::PlanningOptions ThesisPlanningOptions() {
  proto::PlanningOptions o = DefaultPlanningOptions();
  o.mutable_reactive()->set_detect_pits(false);
  o.mutable_reactive()->set_side_margin_m(0.0);  // the box exactly the rover's width
  auto* f = o.mutable_flow();
  f->set_lookahead_intercept(false);
  f->set_grow_with_uncertainty(false);
  f->set_merge_overlapping(false);
  f->set_escape_stagnation(false);
  // The thesis modelled the obstacles as given: no flow margin beyond the boundary.
  f->set_flow_margin_m(0.0);
  return o;
}

std::vector<double> CandidateHeadingsDeg(const proto::ReactiveAvoiderOptions& reactive) {
  if (reactive.candidate_headings_deg_size() > 0) {
    return {reactive.candidate_headings_deg().begin(), reactive.candidate_headings_deg().end()};
  }
  std::vector<double> out{0.0};
  for (double h = reactive.heading_step_deg(); h <= reactive.heading_span_deg() + 1e-9; h += reactive.heading_step_deg()) {
    out.push_back(h);
    out.push_back(-h);
  }
  return out;
}

double RoverRadiusM(const proto::PlanningRoverGeometry& rover) {
  return 0.5 * std::hypot(rover.frontal_width_m(), rover.length_m());
}

Status ValidatePlanningOptions(const proto::PlanningOptions& o) {
  const auto& g = o.rover();
  for (const Status& s : {
           Need(Finite(g.wheel_radius_m()) && g.wheel_radius_m() > 0, "rover.wheel_radius_m must be > 0"),
           Need(Finite(g.frontal_width_m()) && g.frontal_width_m() > 0, "rover.frontal_width_m must be > 0"),
           Need(Finite(g.length_m()) && g.length_m() > 0, "rover.length_m must be > 0"),
       }) {
    if (!s.ok()) return s;
  }
  const auto& r = o.reactive();
  for (const Status& s : {
           Need(Finite(r.lookahead_m()) && r.lookahead_m() > 0, "reactive.lookahead_m must be > 0"),
           Need(Finite(r.heading_span_deg()) && r.heading_span_deg() >= 0 && r.heading_span_deg() <= 180,
                "reactive.heading_span_deg must be in [0, 180]"),
           Need(Finite(r.heading_step_deg()) && r.heading_step_deg() > 0, "reactive.heading_step_deg must be > 0"),
           Need(Finite(r.forward_deadband_deg()) && r.forward_deadband_deg() > 0 && r.forward_deadband_deg() < 90,
                "reactive.forward_deadband_deg must be in (0, 90)"),
           Need(Finite(r.step_m()) && r.step_m() > 0, "reactive.step_m must be > 0"),
           Need(Finite(r.turn_step_deg()) && r.turn_step_deg() > 0 && r.turn_step_deg() <= 180,
                "reactive.turn_step_deg must be in (0, 180]"),
           Need(Finite(r.ignore_below_m()) && r.ignore_below_m() >= 0, "reactive.ignore_below_m must be >= 0"),
           Need(r.history_length() >= 2, "reactive.history_length must be >= 2"),
           Need(r.oscillation_reversals() >= 2 && r.oscillation_reversals() <= r.history_length(),
                "reactive.oscillation_reversals must be in [2, history_length]"),
           Need(Finite(r.oscillation_break_deg()) && r.oscillation_break_deg() > 0 && r.oscillation_break_deg() <= 180,
                "reactive.oscillation_break_deg must be in (0, 180]"),
           Need(Finite(r.pit_depth_m()) && r.pit_depth_m() > 0, "reactive.pit_depth_m must be > 0"),
           Need(Finite(r.unseen_cell_weight()) && r.unseen_cell_weight() >= 0, "reactive.unseen_cell_weight must be >= 0"),
           Need(Finite(r.side_margin_m()) && r.side_margin_m() >= 0, "reactive.side_margin_m must be >= 0"),
       }) {
    if (!s.ok()) return s;
  }
  for (double h : r.candidate_headings_deg()) {
    if (!Finite(h) || std::abs(h) > 180) return Status::Error("planning options: reactive.candidate_headings_deg must be in [-180, 180]");
  }
  const auto& f = o.flow();
  for (const Status& s : {
           Need(Finite(f.heading_deadband_deg()) && f.heading_deadband_deg() > 0 && f.heading_deadband_deg() < 90,
                "flow.heading_deadband_deg must be in (0, 90)"),
           Need(Finite(f.turn_step_deg()) && f.turn_step_deg() > 0 && f.turn_step_deg() <= 180,
                "flow.turn_step_deg must be in (0, 180]"),
           Need(Finite(f.step_m()) && f.step_m() > 0, "flow.step_m must be > 0"),
           Need(Finite(f.goal_tolerance_m()) && f.goal_tolerance_m() > 0, "flow.goal_tolerance_m must be > 0"),
           Need(Finite(f.clearance_m()) && f.clearance_m() >= 0, "flow.clearance_m must be >= 0"),
           Need(Finite(f.flow_margin_m()) && f.flow_margin_m() >= 0, "flow.flow_margin_m must be >= 0"),
           Need(Finite(f.yard_margin_m()) && f.yard_margin_m() >= 0, "flow.yard_margin_m must be >= 0"),
           Need(Finite(f.min_step_m()) && f.min_step_m() > 0 && f.min_step_m() <= f.step_m(),
                "flow.min_step_m must be in (0, step_m]"),
           Need(Finite(f.uncertainty_sigmas()) && f.uncertainty_sigmas() > 0, "flow.uncertainty_sigmas must be > 0"),
           Need(Finite(f.max_uncertainty_growth_m()) && f.max_uncertainty_growth_m() >= 0,
                "flow.max_uncertainty_growth_m must be >= 0"),
           Need(Finite(f.stagnation_speed_fraction()) && f.stagnation_speed_fraction() > 0 &&
                    f.stagnation_speed_fraction() < 1,
                "flow.stagnation_speed_fraction must be in (0, 1)"),
           Need(f.cycle_window_steps() >= 4, "flow.cycle_window_steps must be >= 4"),
           Need(Finite(f.cycle_radius_m()) && f.cycle_radius_m() > 0, "flow.cycle_radius_m must be > 0"),
           Need(f.escape_steps() >= 1, "flow.escape_steps must be >= 1"),
       }) {
    if (!s.ok()) return s;
  }
  const auto& m = o.map_obstacles();
  for (const Status& s : {
           Need(Finite(m.cell_m()) && m.cell_m() > 0, "map_obstacles.cell_m must be > 0"),
           Need(Finite(m.min_height_m()) && m.min_height_m() >= 0, "map_obstacles.min_height_m must be >= 0"),
           Need(Finite(m.ground_window_m()) && m.ground_window_m() > m.cell_m(),
                "map_obstacles.ground_window_m must be > cell_m"),
           Need(Finite(m.ground_percentile()) && m.ground_percentile() >= 0 && m.ground_percentile() <= 1,
                "map_obstacles.ground_percentile must be in [0, 1]"),
           Need(m.min_cells() >= 1, "map_obstacles.min_cells must be >= 1"),
           Need(m.min_points_per_cell() >= 1, "map_obstacles.min_points_per_cell must be >= 1"),
           Need(Finite(m.max_range_m()) && m.max_range_m() >= 0, "map_obstacles.max_range_m must be >= 0"),
           Need(Finite(m.same_obstacle_m()) && m.same_obstacle_m() >= 0, "map_obstacles.same_obstacle_m must be >= 0"),
           Need(Finite(m.ellipse_ratio()) && m.ellipse_ratio() >= 1, "map_obstacles.ellipse_ratio must be >= 1"),
           Need(Finite(m.outline_margin_m()) && m.outline_margin_m() >= 0, "map_obstacles.outline_margin_m must be >= 0"),
       }) {
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

}  // namespace rover
