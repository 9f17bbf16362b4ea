// The reactive avoider of thesis 3.2: the free heading with the least turn, pits, trenches and
// drop-offs as hazards (5.2.1), and the motion history that breaks an oscillation.
#include "rover_server/planning/reactive_avoider.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "common/geometry/pose2.h"
#include "rover_server/planning/planning_options.h"

namespace rover {
namespace {

ReactiveAvoider Make(const proto::PlanningOptions& o) {
  auto a = ReactiveAvoider::Create(o.reactive(), o.rover());
  EXPECT_TRUE(a.ok()) << a.status().message();
  return std::move(a).value();
}

// A rock: a disc of points up to `height` at (x, y), rover frame.
void AddRock(std::vector<Eigen::Vector3f>* points, double x, double y, double radius, double height) {
  for (double dx = -radius; dx <= radius; dx += 0.02) {
    for (double dy = -radius; dy <= radius; dy += 0.02) {
      if (dx * dx + dy * dy <= radius * radius) points->emplace_back(x + dx, y + dy, height);
    }
  }
}

// Flat ground points (textured soil the cameras matched) over the whole field of view.
void AddGround(std::vector<Eigen::Vector3f>* points, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 400; ++k) points->emplace_back(0.3 + 1.7 * u(rng), -1.5 + 3.0 * u(rng), 0.01 * (u(rng) - 0.5));
}

TEST(ReactiveAvoiderTest, ClearWayGoesForwardTwentyCentimetres) {
  std::mt19937 rng(1);
  TerrainView view;
  AddGround(&view.points_rover_m, rng);
  AddRock(&view.points_rover_m, 1.0, 0.0, 0.05, 0.04);  // below half a wheel: does not count
  ReactiveAvoider a = Make(DefaultPlanningOptions());
  const StepDecision d = a.Decide(view);
  ASSERT_EQ(d.action, StepDecision::Action::kForward) << d.why;
  EXPECT_NEAR(d.distance_m, 0.20, 1e-12);
}

TEST(ReactiveAvoiderTest, PicksTheFreeHeadingWithTheLeastTurn) {
  std::mt19937 rng(2);
  TerrainView view;
  AddGround(&view.points_rover_m, rng);
  // A rock dead ahead and one a little to the left: the nearest free heading is to the right.
  AddRock(&view.points_rover_m, 1.0, 0.0, 0.15, 0.2);
  AddRock(&view.points_rover_m, 1.0, 0.45, 0.15, 0.2);
  ReactiveAvoider a = Make(DefaultPlanningOptions());
  const StepDecision d = a.Decide(view);
  ASSERT_EQ(d.action, StepDecision::Action::kTurn) << d.why;
  EXPECT_LT(d.turn_rad, 0.0) << d.why;
  EXPECT_NEAR(std::abs(d.turn_rad), DegToRad(10.0), 1e-12);
  // The chosen heading sweeps no rock point, and no free heading turns less.
  int chosen_points = -1;
  for (const auto& s : a.scores()) {
    if (std::abs(s.heading_rad - d.desired_heading_rad) < 1e-9) chosen_points = s.obstacle_points;
    if (s.hazard == 0.0) {
      EXPECT_GE(std::abs(s.heading_rad), std::abs(d.desired_heading_rad) - 1e-9);
    }
  }
  EXPECT_EQ(chosen_points, 0);
  EXPECT_LT(d.desired_heading_rad, -DegToRad(5.0));
}

TEST(ReactiveAvoiderTest, CountsAPitAsAHazard) {
  std::mt19937 rng(3);
  // A trench ahead: its floor seen 15 cm below the wheel plane, and the near lip's shadowed ground
  // returning nothing where the cameras look.
  TerrainView view;
  for (const auto& p : std::vector<Eigen::Vector3f>{}) view.points_rover_m.push_back(p);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 400; ++k) {
    const double x = 0.3 + 1.7 * u(rng), y = -1.5 + 3.0 * u(rng);
    const bool in_trench = x > 0.9 && x < 1.3 && std::abs(y) < 0.4;
    view.points_rover_m.emplace_back(x, y, in_trench ? -0.15 : 0.0);
  }
  view.coverage = GroundCoverage(0.1, 0.3, 2.0, -1.5, 1.5, GroundCoverage::Cell::kGround);
  for (double x = 0.85; x < 1.35; x += 0.1) {
    for (double y = -0.35; y < 0.4; y += 0.1) view.coverage.Set(x, y, GroundCoverage::Cell::kNoReturn);
  }
  ReactiveAvoider thesis = Make(ThesisPlanningOptions());
  EXPECT_EQ(thesis.Decide(view).action, StepDecision::Action::kForward) << "the thesis's avoider drives into it";
  ReactiveAvoider a = Make(DefaultPlanningOptions());
  const StepDecision d = a.Decide(view);
  EXPECT_EQ(d.action, StepDecision::Action::kTurn) << d.why;
  EXPECT_GT(a.scores().front().pit_points, 0);
  EXPECT_GT(a.scores().front().no_return_cells, 0);

  // A drop-off seen only as missing ground (no points at all beyond it): the coverage alone.
  TerrainView edge;
  edge.coverage = GroundCoverage(0.1, 0.3, 2.0, -1.5, 1.5, GroundCoverage::Cell::kGround);
  for (double x = 1.05; x < 2.0; x += 0.1) {
    for (double y = -0.25; y < 0.3; y += 0.1) edge.coverage.Set(x, y, GroundCoverage::Cell::kNoReturn);
  }
  ReactiveAvoider b = Make(DefaultPlanningOptions());
  EXPECT_EQ(b.Decide(edge).action, StepDecision::Action::kTurn);
}

TEST(ReactiveAvoiderTest, NeverStepsIntoAHazardRightAheadEvenWhenAllHeadingsAreBlocked) {
  TerrainView view;
  // A wall of rock all round, nearest straight ahead.
  for (int deg = -100; deg <= 100; deg += 2) {
    const double h = DegToRad(deg);
    view.points_rover_m.emplace_back(0.5 * std::cos(h), 0.5 * std::sin(h), 0.3);
  }
  ReactiveAvoider a = Make(DefaultPlanningOptions());
  EXPECT_EQ(a.Decide(view).action, StepDecision::Action::kTurn);
}

TEST(ReactiveAvoiderTest, BreaksAnOscillationWithATwentyDegreeTurn) {
  // The best heading flips side every call (what a symmetric gap and noisy maps do).
  TerrainView left, right;
  AddRock(&left.points_rover_m, 1.0, 0.0, 0.3, 0.2);
  right = left;
  AddRock(&left.points_rover_m, 1.0, -0.6, 0.4, 0.2);   // blocks the right: go left
  AddRock(&right.points_rover_m, 1.0, 0.6, 0.4, 0.2);   // blocks the left: go right
  ReactiveAvoider a = Make(DefaultPlanningOptions());
  std::vector<StepDecision> ds;
  for (int k = 0; k < 6; ++k) ds.push_back(a.Decide(k % 2 == 0 ? left : right));
  EXPECT_GT(ds[0].turn_rad, 0.0);
  EXPECT_LT(ds[1].turn_rad, 0.0);
  EXPECT_GT(ds[2].turn_rad, 0.0);
  // Three alternating turns: the fourth is the 20 deg break, in the first turn's direction.
  ASSERT_EQ(ds[3].action, StepDecision::Action::kTurn);
  EXPECT_NEAR(ds[3].turn_rad, DegToRad(20.0), 1e-12) << ds[3].why;
  EXPECT_GE(a.oscillation_breaks(), 1);
}

TEST(ReactiveAvoiderTest, IgnoresNonFinitePointsAndAnEmptyMap) {
  TerrainView view;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  view.points_rover_m.emplace_back(nan, 0.f, 1.f);
  view.points_rover_m.emplace_back(1.f, nan, 1.f);
  ReactiveAvoider a = Make(DefaultPlanningOptions());
  EXPECT_EQ(a.Decide(view).action, StepDecision::Action::kForward);
  EXPECT_EQ(a.Decide(TerrainView{}).action, StepDecision::Action::kForward);
}

}  // namespace
}  // namespace rover
