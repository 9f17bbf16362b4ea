#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include <Eigen/Core>

#include "common/status/status.h"
#include "proto/planning.pb.h"
#include "rover_server/planning/step_decision.h"

namespace rover {

// What the cameras made of the ground ahead, in the rover frame (x forward, y left, z up, origin
// on the ground under the body centre), on a grid of cell_m cells: cell (i, j) covers
// x in [x_min_m + i cell_m, + cell_m), y in [y_min_m + j cell_m, + cell_m).
//   kNotInView: no camera looks there (outside the field of view, or hidden by something nearer):
//               nothing is known and nothing is counted.
//   kGround:    the cameras looked and saw something consistent with ground at the wheel plane
//               (a matched point near z = 0, or image texture like the ground's where that ground
//               point projects).
//   kNoReturn:  the cameras looked where this ground should be and nothing consistent with it
//               came back: no match, or only matches far below the wheel plane. A pit, a trench
//               or a drop-off looks like this.
// The caller (who has the camera model and the terrain map's examined pixels) fills it; the
// avoider keeps OpenCV out. Cells outside the grid are kNotInView.
struct GroundCoverage {
  enum class Cell : std::uint8_t { kNotInView, kGround, kNoReturn };
  double cell_m = 0.1;
  double x_min_m = 0.0, y_min_m = -1.0;
  int cols = 0, rows = 0;     // cols along x, rows along y
  std::vector<Cell> cells;    // row-major: cells[j * cols + i]

  GroundCoverage() = default;
  GroundCoverage(double cell_m, double x_min_m, double x_max_m, double y_min_m, double y_max_m,
                 Cell fill = Cell::kNotInView);
  Cell At(double x_m, double y_m) const;
  void Set(double x_m, double y_m, Cell cell);
  bool empty() const { return cells.empty(); }
};

// The avoider's input for one step.
struct TerrainView {
  std::vector<Eigen::Vector3f> points_rover_m;  // the terrain map's points, rover frame
  GroundCoverage coverage;                      // empty: pits are seen only as points far below
};

// Reactive obstacle avoidance (thesis 3.2): sweep a box of the rover's frontal width
// lookahead_m ahead at each candidate heading, count the terrain points inside that rise more
// than ignore_below_m above the wheel plane; take the heading with the fewest points and, among
// those, the least turn; under forward_deadband_deg go step_m forward, else turn turn_step_deg
// toward it. With detect_pits, points more than pit_depth_m below the wheel plane count too, and
// kNoReturn cells inside the box count unseen_cell_weight each (thesis 5.2.1's pits, trenches and
// drop-offs). A history of the decided motions breaks oscillations (alternating turns with no
// forward step) with one oscillation_break_deg turn. The decided step is taken as executed: call
// Decide once per executed step, Reset() at a new run.
class ReactiveAvoider {
 public:
  static StatusOr<ReactiveAvoider> Create(const proto::ReactiveAvoiderOptions& options,
                                          const proto::PlanningRoverGeometry& rover);

  StepDecision Decide(const TerrainView& view);
  void Reset();

  // Each candidate heading's count at the latest decision (the console may draw them).
  struct HeadingScore {
    double heading_rad = 0.0;  // rover frame, CCW+
    int obstacle_points = 0;   // points above ignore_below_m
    int pit_points = 0;        // points below -pit_depth_m (detect_pits)
    int no_return_cells = 0;   // kNoReturn cells in the box (detect_pits)
    double hazard = 0.0;       // what is minimised
  };
  const std::vector<HeadingScore>& scores() const { return scores_; }
  int oscillation_breaks() const { return oscillation_breaks_; }

  // The box swept at heading_rad (from the body centre through lookahead_m past the front, the
  // rover's frontal width wide): whether the rover-frame ground point (x, y) lies inside it.
  bool InBox(double x_m, double y_m, double heading_rad) const;

 private:
  ReactiveAvoider(const proto::ReactiveAvoiderOptions& options, double half_width_m, double ignore_below_m);
  bool Oscillating() const;
  bool InBoxOf(double x_m, double y_m, double heading_rad, double length_m) const;
  HeadingScore Score(const TerrainView& view, double heading_rad, double length_m) const;
  void Remember(const StepDecision& decision);

  proto::ReactiveAvoiderOptions options_;
  double half_width_m_;
  double ignore_below_m_;
  double front_m_ = 0.315;  // body centre to the front: half the rover's length
  std::vector<double> headings_rad_;
  std::vector<HeadingScore> scores_;
  std::vector<Eigen::Vector3f> hazards_;  // this decision's points that can count
  std::deque<StepDecision::Action> history_;
  std::deque<double> history_turn_rad_;
  int oscillation_breaks_ = 0;
};

}  // namespace rover
