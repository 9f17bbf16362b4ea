// One whole navigation cycle on one core, as goto runs it on the rover, rendering excluded: the
// 256x243 pair's terrain map, its registration against the previous map and the EKF update
// (PerceptionService::Look), the world map's obstacles, and the flow navigator's decision. The
// pairs are rendered once beforehand in the thesis's obstructed yard, 20 cm apart, and replayed
// in turn with the odometry between them.
// Run: build/bin/navigation_cycle_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <chrono>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "common/options/options_loader.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/planning/flow_navigator.h"
#include "rover_server/planning/map_obstacles.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/sim/sim_rover.h"

namespace rover {
namespace {

class ReplayCamera : public StereoCameraInterface {
 public:
  explicit ReplayCamera(std::vector<StereoFrame> frames) : frames_(std::move(frames)) {}
  StatusOr<StereoFrame> Capture() override { return frames_[next_++ % frames_.size()]; }
  std::size_t next() const { return next_; }

 private:
  std::vector<StereoFrame> frames_;
  std::size_t next_ = 0;
};

struct Scene {
  proto::RoverConfig config;
  std::vector<StereoFrame> frames;
  Pose2 start;
  Eigen::Vector2d goal;
};

Scene& TheScene() {
  static Scene* scene = [] {
    auto* s = new Scene;
    const std::string deploy = std::string(ROVER_SOURCE_DIR) + "/deploy";
    s->config = SimRover::DefaultConfig();
    *s->config.mutable_perception() = DefaultPerceptionOptions();
    *s->config.mutable_estimation() = DefaultEstimationOptions();
    *s->config.mutable_planning() = DefaultPlanningOptions();
    (void)LoadLayeredOptions(deploy + "/config", {}, &s->config);
    s->config.mutable_sim()->set_world_file(deploy + "/worlds/obstructed_goal.textproto");
    s->config.mutable_sim()->set_real_time_factor(0.0);
    s->config.mutable_sim()->set_ideal_drive(true);
    auto rover = SimRover::Create(s->config, deploy);
    if (!rover.ok()) std::abort();
    s->start = (*rover)->start_pose();
    s->goal = {(*rover)->world().spec().goals(0).x_m(), (*rover)->world().spec().goals(0).y_m()};
    for (int k = 0; k < 2; ++k) {
      auto frame = (*rover)->hardware().stereo->Capture();
      if (!frame.ok()) std::abort();
      s->frames.push_back(*frame);
      (*rover)->drive().Forward(0.2 / (*rover)->drive().NominalSpeedMPerS());
    }
    return s;
  }();
  return *scene;
}

void BM_NavigationCycle(benchmark::State& state) {
  Scene& scene = TheScene();
  ReplayCamera camera(scene.frames);
  RoverHardware hardware;
  hardware.stereo = &camera;
  auto perception = PerceptionService::Create(scene.config.perception(), std::string(ROVER_SOURCE_DIR) + "/deploy");
  if (!perception.ok()) {
    state.SkipWithError(perception.status().message().c_str());
    return;
  }
  RoverStateStore store(scene.start, scene.config.estimation());
  auto navigator = FlowNavigator::Create(scene.config.planning().flow(), scene.config.planning().rover());
  auto finder = MapObstacleFinder::Create(scene.config.planning().map_obstacles(), scene.config.planning().rover());
  if (!navigator.ok() || !finder.ok()) {
    state.SkipWithError("planning options");
    return;
  }
  navigator->SetGoal(scene.goal, 0.3);
  double map_ms = 0.0, registration_ms = 0.0, plan_ms = 0.0;
  std::size_t points = 0, obstacles = 0;
  for (auto _ : state) {
    // The odometry between the replayed pairs: 20 cm forward, then back to the first.
    DriveResult motion;
    motion.distance_m = camera.next() % 2 == 1 ? 0.2 : -0.2;
    if (camera.next() > 0) store.ApplyOdometry(motion);
    auto looked = (*perception)->Look(hardware, store, nullptr);
    if (!looked.ok()) {
      state.SkipWithError(looked.status().message().c_str());
      return;
    }
    map_ms += looked->map->times.total_ms;
    registration_ms += looked->registration.time_ms;
    points += looked->map->points.size();
    const auto t0 = std::chrono::steady_clock::now();
    const RoverStateSnapshot s = store.Snapshot();
    std::size_t n = 0;
    std::vector<Eigen::Vector3f> world;
    for (const WorldMap::Voxel& v : (*perception)->WorldMapVoxels(&n)) world.push_back(v.mean_m());
    std::vector<Obstacle> found = finder->FromWorldPoints(world, s.T_world_rover);
    obstacles += found.size();
    navigator->SetObstacles(std::move(found));
    benchmark::DoNotOptimize(navigator->Decide(s.T_world_rover, s.covariance));
    plan_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["terrain_map_ms"] = map_ms / n;
  state.counters["registration_ms"] = registration_ms / n;
  state.counters["plan_ms"] = plan_ms / n;
  state.counters["points"] = static_cast<double>(points) / n;
  state.counters["obstacles"] = static_cast<double>(obstacles) / n;
}
BENCHMARK(BM_NavigationCycle)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace
}  // namespace rover

BENCHMARK_MAIN();
