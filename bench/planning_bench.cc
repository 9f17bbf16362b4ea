// The planners' costs on one core: one velocity query of the potential-flow field with 50
// obstacles (target <= 20 us), one step decision of each planner (target <= 1 ms), and the parts
// a decision may add (the escape's grid A*, obstacles from the world map).
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "common/geometry/pose2.h"
#include "rover_server/planning/flow_navigator.h"
#include "rover_server/planning/grid_astar.h"
#include "rover_server/planning/map_obstacles.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/planning/potential_flow.h"
#include "rover_server/planning/reactive_avoider.h"

namespace rover {
namespace {

// n rocks, half circles half ellipses, 0.1-0.35 m, spread over a square of side_m.
std::vector<Obstacle> Rocks(int n, double side_m, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Obstacle> out;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d c(side_m * u(rng), side_m * u(rng));
    if (k % 2 == 0) {
      out.push_back(Obstacle::Circle(c, 0.1 + 0.25 * u(rng), k + 1));
    } else {
      const double a = 0.15 + 0.2 * u(rng);
      out.push_back(Obstacle::Ellipse(c, a, a * (0.3 + 0.6 * u(rng)), 2 * kPi * u(rng), k + 1));
    }
  }
  return out;
}

void BM_FlowVelocity(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<Obstacle> bodies = Rocks(n, 20.0, 1);
  for (Obstacle& o : bodies) o = Grown(o, 0.54);
  const PotentialFlow flow({19.0, 19.0}, bodies);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(0.0, 20.0);
  std::vector<Eigen::Vector2d> queries(1024);
  for (auto& q : queries) q = {u(rng), u(rng)};
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(flow.Velocity(queries[i++ & 1023]));
  }
}
BENCHMARK(BM_FlowVelocity)->Arg(10)->Arg(50);

// One decision of the flow navigator with everything on (field rebuilt, merges, the look-ahead
// intercept and the step check), the rover between rocks heading off the streamline. Rocks are
// spread over 20 x 20 m (50) or the 6 x 6 m yard (10).
void BM_FlowDecision(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const double side = n > 20 ? 20.0 : 6.0;
  const bool thesis = state.range(1) != 0;
  const proto::PlanningOptions o = thesis ? ThesisPlanningOptions() : DefaultPlanningOptions();
  FlowNavigator nav = FlowNavigator::Create(o.flow(), o.rover()).value();
  nav.SetYard({0.0, side, 0.0, side});
  nav.SetObstacles(Rocks(n, side, 3));
  nav.SetGoal({side - 0.6, side - 0.6});
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(0.6, side - 0.6);
  std::vector<Pose2> poses;
  while (poses.size() < 64) {
    const Pose2 p{u(rng), u(rng), u(rng)};
    bool clear = true;
    for (const Obstacle& r : Rocks(n, side, 3)) clear = clear && r.SignedDistance({p.x_m, p.y_m}) > 0.6;
    if (clear) poses.push_back(p);
  }
  const Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity() * 0.01;
  // cold: the obstacles set anew before every decision (the maps changed: every outline grown
  // and merged again); warm: the same obstacles, the rover somewhere else each time.
  const bool cold = state.range(2) != 0;
  const std::vector<Obstacle> rocks = Rocks(n, side, 3);
  std::size_t i = 0;
  int escapes = 0;
  for (auto _ : state) {
    nav.ResetHistory();
    if (cold) nav.SetObstacles(rocks);
    benchmark::DoNotOptimize(nav.Decide(poses[i++ & 63], covariance));
    escapes += nav.counters().escapes;
  }
  state.counters["escapes"] = benchmark::Counter(escapes, benchmark::Counter::kAvgIterations);
  state.SetLabel(std::string(thesis ? "thesis" : "improved") + (cold ? ", cold" : ", warm"));
}
BENCHMARK(BM_FlowDecision)
    ->Args({10, 0, 0})->Args({10, 0, 1})->Args({10, 1, 0})
    ->Args({50, 0, 0})->Args({50, 0, 1})->Args({50, 1, 0})
    ->Unit(benchmark::kMicrosecond);

// The escape's grid A* across the 6 x 6 m yard round 10 rocks (5 cm cells).
void BM_GridAStar(benchmark::State& state) {
  std::vector<Obstacle> blocked = Rocks(10, 6.0, 5);
  for (Obstacle& o : blocked) o = Grown(o, 0.5);
  for (auto _ : state) {
    benchmark::DoNotOptimize(PlanGridPath({0, 6, 0, 6}, blocked, {0.5, 0.5}, {5.5, 5.5}, 0.05, 0.39));
  }
}
BENCHMARK(BM_GridAStar)->Unit(benchmark::kMicrosecond);

// One reactive decision on a terrain map of n points (the simulated maps hold 20-120; the thesis's
// denser ones about 12,600) with a 10 cm coverage grid of the ground ahead.
void BM_ReactiveDecision(benchmark::State& state) {
  const proto::PlanningOptions o = DefaultPlanningOptions();
  ReactiveAvoider avoider = ReactiveAvoider::Create(o.reactive(), o.rover()).value();
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> x(0.3, 2.5), y(-1.5, 1.5), z(-0.1, 0.3);
  TerrainView view;
  for (int k = 0; k < state.range(0); ++k) view.points_rover_m.emplace_back(x(rng), y(rng), z(rng));
  view.coverage = GroundCoverage(0.1, 0.3, 2.5, -1.5, 1.5, GroundCoverage::Cell::kGround);
  for (int k = 0; k < 20; ++k) view.coverage.Set(x(rng), y(rng), GroundCoverage::Cell::kNoReturn);
  for (auto _ : state) {
    avoider.Reset();
    benchmark::DoNotOptimize(avoider.Decide(view));
  }
}
BENCHMARK(BM_ReactiveDecision)->Arg(120)->Arg(12600)->Unit(benchmark::kMicrosecond);

// Obstacles from a world map of n voxels over the 6 x 6 m yard (ground and 10 rocks).
void BM_MapObstacles(benchmark::State& state) {
  const proto::PlanningOptions o = DefaultPlanningOptions();
  MapObstacleFinder finder = MapObstacleFinder::Create(o.map_obstacles(), o.rover()).value();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 6.0);
  std::normal_distribution<double> noise(0.0, 0.005);
  const std::vector<Obstacle> rocks = Rocks(10, 6.0, 8);
  std::vector<Eigen::Vector3f> points;
  for (int k = 0; k < state.range(0); ++k) {
    const Eigen::Vector2d p(u(rng), u(rng));
    double z = noise(rng);
    for (const Obstacle& r : rocks) {
      if (r.Contains(p)) z = 0.15 * std::sqrt(std::max(0.0, 1.0 - r.Level(p)));
    }
    points.emplace_back(p.x(), p.y(), z);
  }
  for (auto _ : state) {
    benchmark::DoNotOptimize(finder.FromWorldPoints(points, {3.0, 3.0, 0.0}));
  }
}
BENCHMARK(BM_MapObstacles)->Arg(20000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rover

BENCHMARK_MAIN();
