// The flow navigator's steps, its refusals, the look-ahead against the thesis's finite-step flaw
// (fig. 3.16), and the whole loop in a kinematic toy over many random obstructed yards.
#include "rover_server/planning/flow_navigator.h"

#include <cmath>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>

#include "rover_server/planning/planning_options.h"
#include "tests/planning/kinematic_toy.h"

namespace rover {
namespace {

FlowNavigator Make(const proto::PlanningOptions& o) {
  auto nav = FlowNavigator::Create(o.flow(), o.rover());
  EXPECT_TRUE(nav.ok()) << nav.status().message();
  return std::move(nav).value();
}

const Eigen::Matrix3d kSmallCovariance = Eigen::Matrix3d::Identity() * 1e-4;

TEST(FlowNavigatorTest, RefusesAGoalInsideAnObstacle) {
  FlowNavigator nav = Make(DefaultPlanningOptions());
  nav.SetObstacles({Obstacle::Circle({3.0, 3.0}, 0.3, 7)});
  nav.SetGoal({3.2, 3.0});
  const StepDecision d = nav.Decide({1.0, 1.0, 0.0}, kSmallCovariance);
  EXPECT_EQ(d.action, StepDecision::Action::kStop);
  EXPECT_TRUE(d.refusal);
  EXPECT_NE(d.why.find("goal inside an obstacle"), std::string::npos) << d.why;
  EXPECT_FALSE(nav.CheckGoal().ok());
}

TEST(FlowNavigatorTest, RefusesAGoalOutsideTheYard) {
  FlowNavigator nav = Make(DefaultPlanningOptions());
  nav.SetGoal({6.5, 3.0});
  const StepDecision d = nav.Decide({1.0, 1.0, 0.0}, kSmallCovariance);
  EXPECT_EQ(d.action, StepDecision::Action::kStop);
  EXPECT_TRUE(d.refusal);
  EXPECT_NE(d.why.find("goal outside the yard"), std::string::npos) << d.why;
}

TEST(FlowNavigatorTest, StopsOnANonFiniteEstimateOrCovariance) {
  FlowNavigator nav = Make(DefaultPlanningOptions());
  nav.SetGoal({5.0, 5.0});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  StepDecision d = nav.Decide({nan, 1.0, 0.0}, kSmallCovariance);
  EXPECT_EQ(d.action, StepDecision::Action::kStop);
  EXPECT_TRUE(d.refusal);
  EXPECT_NE(d.why.find("not finite"), std::string::npos);
  Eigen::Matrix3d bad = kSmallCovariance;
  bad(0, 1) = nan;
  d = nav.Decide({1.0, 1.0, 0.0}, bad);
  EXPECT_EQ(d.action, StepDecision::Action::kStop);
  EXPECT_NE(d.why.find("covariance"), std::string::npos);
  FlowNavigator unset = Make(DefaultPlanningOptions());
  EXPECT_EQ(unset.Decide({1.0, 1.0, 0.0}, kSmallCovariance).action, StepDecision::Action::kStop);
}

TEST(FlowNavigatorTest, ThesisTurnsTenDegreesUntilWithinFiveThenStepsTwentyCentimetres) {
  FlowNavigator nav = Make(ThesisPlanningOptions());
  nav.SetGoal({5.0, 1.0});
  Pose2 pose{1.0, 1.0, DegToRad(37.0)};
  StepDecision d = nav.Decide(pose, kSmallCovariance);
  ASSERT_EQ(d.action, StepDecision::Action::kTurn);
  EXPECT_NEAR(d.turn_rad, DegToRad(-10.0), 1e-12);
  int turns = 0;
  while (d.action == StepDecision::Action::kTurn && turns < 10) {
    pose.yaw_rad += d.turn_rad;
    ++turns;
    d = nav.Decide(pose, kSmallCovariance);
  }
  EXPECT_EQ(turns, 4);  // 37 -> 27 -> 17 -> 7 -> -3 deg
  ASSERT_EQ(d.action, StepDecision::Action::kForward);
  EXPECT_NEAR(d.distance_m, 0.20, 1e-12);
}

TEST(FlowNavigatorTest, ArrivesWithinTheTolerance) {
  FlowNavigator nav = Make(DefaultPlanningOptions());
  nav.SetGoal({3.0, 3.0}, 0.25);
  EXPECT_EQ(nav.Decide({3.2, 3.1, 1.0}, kSmallCovariance).action, StepDecision::Action::kArrived);
  EXPECT_NE(nav.Decide({3.3, 3.1, 1.0}, kSmallCovariance).action, StepDecision::Action::kArrived);
}

// Fig. 3.16(a): heading for the rock's front stagnation point, 10 cm short of its boundary (the
// flow on the centre line points straight at the rock), the thesis steps its 20 cm and ends inside;
// the look-ahead shortens the step or turns instead.
TEST(FlowNavigatorTest, LookaheadPreventsAStepIntoABoundaryThatTheBaselineTakes) {
  const Obstacle rock = Obstacle::Circle({3.0, 3.0}, 0.15, 1);
  const proto::PlanningOptions thesis = ThesisPlanningOptions();
  FlowNavigator baseline = Make(thesis);
  baseline.SetObstacles({rock});
  baseline.SetGoal({5.5, 3.0});
  const double boundary = 0.15 + RoverRadiusM(thesis.rover()) + thesis.flow().clearance_m();
  const Pose2 pose{3.0 - boundary - 0.10, 3.0, 0.0};
  const StepDecision b = baseline.Decide(pose, kSmallCovariance);
  ASSERT_EQ(b.action, StepDecision::Action::kForward) << b.why;
  const Eigen::Vector2d end_b(pose.x_m + b.distance_m * std::cos(pose.yaw_rad), pose.y_m + b.distance_m * std::sin(pose.yaw_rad));
  ASSERT_FALSE(baseline.safety_boundaries().empty());
  EXPECT_TRUE(baseline.safety_boundaries()[0].Contains(end_b)) << "the baseline's step should end inside";

  proto::PlanningOptions improved = thesis;
  improved.mutable_flow()->set_lookahead_intercept(true);
  FlowNavigator nav = Make(improved);
  nav.SetObstacles({rock});
  nav.SetGoal({5.5, 3.0});
  const StepDecision d = nav.Decide(pose, kSmallCovariance);
  if (d.action == StepDecision::Action::kForward) {
    for (int k = 1; k <= 50; ++k) {
      const double s = d.distance_m * k / 50.0;
      const Eigen::Vector2d p(pose.x_m + s * std::cos(pose.yaw_rad), pose.y_m + s * std::sin(pose.yaw_rad));
      EXPECT_FALSE(nav.safety_boundaries()[0].Contains(p)) << "at " << s << " m: " << d.why;
    }
  } else {
    EXPECT_EQ(d.action, StepDecision::Action::kTurn) << d.why;
  }
}

TEST(FlowNavigatorTest, OverlappingObstaclesAreMergedAndTheGoalIsNeverSwallowed) {
  proto::PlanningOptions o = DefaultPlanningOptions();
  FlowNavigator nav = Make(o);
  nav.SetObstacles({Obstacle::Circle({3.0, 2.8}, 0.2, 1), Obstacle::Circle({3.0, 3.3}, 0.2, 2)});
  nav.SetGoal({5.0, 3.0});
  (void)nav.Decide({1.0, 3.0, 0.0}, kSmallCovariance);
  ASSERT_EQ(nav.field().bodies().size(), 1u);
  for (const Eigen::Vector2d& p : nav.safety_boundaries()[0].Outline(64)) EXPECT_TRUE(nav.field().bodies()[0].Contains(p) || nav.field().bodies()[0].Level(p) < 1.0 + 1e-9);
  for (const Eigen::Vector2d& p : nav.safety_boundaries()[1].Outline(64)) EXPECT_LT(nav.field().bodies()[0].Level(p), 1.0 + 1e-9);
  // A goal in the gap between them: the merge is skipped rather than swallow it.
  FlowNavigator gap = Make(o);
  gap.SetObstacles({Obstacle::Circle({3.0, 2.0}, 0.2, 1), Obstacle::Circle({3.0, 3.5}, 0.2, 2)});
  gap.SetGoal({3.0, 2.75});
  ASSERT_TRUE(gap.CheckGoal().ok()) << gap.CheckGoal().message();
  (void)gap.Decide({1.0, 3.0, 0.0}, kSmallCovariance);
  for (const Obstacle& b : gap.field().bodies()) EXPECT_FALSE(b.Contains({3.0, 2.75}));
}

TEST(FlowNavigatorTest, ExpandingObstaclesGrowWithTheCovarianceUpToTheCap) {
  FlowNavigator nav = Make(DefaultPlanningOptions());
  nav.SetObstacles({Obstacle::Circle({3.0, 3.0}, 0.2, 1)});
  nav.SetGoal({5.0, 3.0});
  (void)nav.Decide({1.0, 3.0, 0.0}, Eigen::Matrix3d::Identity() * 0.0);
  const double r0 = nav.safety_boundaries()[0].radius_m;
  Eigen::Matrix3d p = Eigen::Matrix3d::Zero();
  p(0, 0) = 0.05 * 0.05;
  p(1, 1) = 0.02 * 0.02;
  (void)nav.Decide({1.0, 3.0, 0.0}, p);
  EXPECT_NEAR(nav.safety_boundaries()[0].radius_m - r0, 2 * 0.05, 1e-9);
  (void)nav.Decide({1.0, 3.0, 0.0}, Eigen::Matrix3d::Identity());
  EXPECT_NEAR(nav.safety_boundaries()[0].radius_m - r0, 0.25, 1e-9);
}

struct Rates {
  int runs = 0, arrived = 0, clean = 0, intrusion_runs = 0, intrusions = 0;
  double decisions = 0.0;
  std::map<std::string, int> failures;
};

Rates RunToy(const proto::PlanningOptions& o, int fields, double slip) {
  Rates r;
  const double radius = RoverRadiusM(o.rover());
  for (int seed = 1; seed <= fields; ++seed) {
    const toy::Field f = toy::RandomField(seed, radius, DefaultPlanningOptions().flow().clearance_m());
    FlowNavigator nav = Make(o);
    const toy::RunResult run = toy::Run(f, nav, radius, 800, slip, seed);
    ++r.runs;
    r.arrived += run.arrived;
    r.clean += run.arrived && run.intrusions == 0;
    r.intrusions += run.intrusions;
    r.intrusion_runs += run.intrusions > 0;
    r.decisions += run.decisions;
    if (!run.arrived) ++r.failures[run.failure.substr(0, 60)];
  }
  r.decisions /= r.runs;
  return r;
}

void Print(const char* name, const Rates& r) {
  std::printf("%-13s success %d/%d (%.1f%%: arrived, never on a rock), arrived %d, runs with an intrusion %d, "
              "intrusions %d, mean decisions %.0f\n",
              name, r.clean, r.runs, 100.0 * r.clean / r.runs, r.arrived, r.intrusion_runs, r.intrusions, r.decisions);
  for (const auto& [why, n] : r.failures) std::printf("          %3d  %s\n", n, why.c_str());
}

// 500 seeded obstructed yards, exact motions: the improved planner practically always arrives and
// never puts the rover's disc on a rock; the thesis's baseline is printed beside it.
TEST(FlowNavigatorToyTest, ImprovedPlannerReachesTheGoalInRandomObstructedYards) {
  const Rates thesis = RunToy(ThesisPlanningOptions(), 500, 0.0);
  const Rates improved = RunToy(DefaultPlanningOptions(), 500, 0.0);
  Print("thesis", thesis);
  Print("improved", improved);
  EXPECT_GE(improved.clean, 490);  // >= 98%
  EXPECT_EQ(improved.intrusions, 0);
  EXPECT_GT(improved.clean, thesis.clean);
}

// The same with 5% slip on every motion (the turns and steps the drive really makes).
TEST(FlowNavigatorToyTest, ImprovedPlannerCopesWithSlip) {
  const Rates improved = RunToy(DefaultPlanningOptions(), 200, 0.05);
  Print("improved+slip", improved);
  EXPECT_GE(improved.clean, 196);
  EXPECT_EQ(improved.intrusions, 0);
}

}  // namespace
}  // namespace rover
