// One cycle of the executive (fig. 3.31) on one core, as the rover runs it, rendering and the
// arm's motion excluded: the 256x243 pair's terrain map, its registration and the EKF update,
// the workspace's segmentation with each sample's interest against the cache, and the reactive
// avoider's decision (or the flow planner's, BM_ExecutiveCycleGoal). The pairs are rendered once
// beforehand in the thesis 4.6 sample field, 20 cm apart, and replayed in turn; each iteration is
// one cycle of ExecutiveBehavior itself, timed by what it reports as its compute
// (ExecutiveStepRecord.compute_ms), so the drive's simulated motion is not counted.
// Run: build/bin/executive_cycle_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "common/options/options_loader.h"
#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/executive.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/sim/sim_rover.h"

namespace rover {
namespace {

class ReplayCamera : public StereoCameraInterface {
 public:
  explicit ReplayCamera(std::vector<StereoFrame> frames) : frames_(std::move(frames)) {}
  StatusOr<StereoFrame> Capture() override { return frames_[next_++ % frames_.size()]; }

 private:
  std::vector<StereoFrame> frames_;
  std::size_t next_ = 0;
};

struct Scene {
  proto::RoverConfig config;
  std::vector<StereoFrame> frames;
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
    s->config.mutable_sim()->set_world_file(deploy + "/worlds/sample_field.textproto");
    s->config.mutable_sim()->set_real_time_factor(0.0);
    s->config.mutable_sim()->set_ideal_drive(true);
    s->config.mutable_perception()->set_look_after_motion(false);
    auto rover = SimRover::Create(s->config, deploy);
    if (!rover.ok()) std::abort();
    for (int k = 0; k < 4; ++k) {
      auto frame = (*rover)->hardware().stereo->Capture();
      if (!frame.ok()) std::abort();
      s->frames.push_back(*frame);
      (*rover)->drive().Forward(0.2 / (*rover)->drive().NominalSpeedMPerS());
    }
    return s;
  }();
  return *scene;
}

// Cycles of one run on the replayed pairs; `goal` switches the avoider for the flow planner.
void RunCycles(benchmark::State& state, bool goal) {
  Scene& scene = TheScene();
  const std::string deploy = std::string(ROVER_SOURCE_DIR) + "/deploy";
  auto rover = SimRover::Create(scene.config, deploy);
  auto perception = PerceptionService::Create(scene.config.perception(), deploy);
  if (!rover.ok() || !perception.ok()) {
    state.SkipWithError("the simulated rover or its perception");
    return;
  }
  ReplayCamera camera(scene.frames);
  RoverHardware hardware = (*rover)->hardware();
  hardware.stereo = &camera;
  RoverStateStore store((*rover)->start_pose(), scene.config.estimation());
  auto arm = MakeArmServices(&hardware, &store, scene.config.manipulation());
  if (!arm.ok() || !*arm) {
    state.SkipWithError("the arm");
    return;
  }
  NavigationServices services(YardBounds{(*rover)->world().size_x_m(), (*rover)->world().size_y_m(), "sample_field"});
  ExecutiveSetup setup;
  setup.navigation.planning = scene.config.planning();
  setup.navigation.services = &services;
  // The segmentation and interest run; no sample module is started (the arm's motion is not
  // the cycle's compute), so every cycle reaches the planner and the drive.
  setup.arm = arm->get();
  setup.options = ResolveExecutiveOptions(scene.config.executive());
  double compute_ms = 0.0;
  std::uint32_t blobs = 0;
  setup.hooks.on_step = [&](const proto::ExecutiveStepRecord& r) {
    compute_ms = r.compute_ms();
    blobs = r.blobs();
  };
  proto::SafetyOptions safety = scene.config.safety();
  BehaviorContext context;
  context.hardware = &hardware;
  context.state = &store;
  context.perception = perception->get();
  context.safety = &safety;
  context.report_progress = [](double) {};
  context.cancelled = [] { return false; };
  proto::Command command;
  proto::AutonomyStart* start = command.mutable_autonomy_start();
  start->set_max_steps(1);
  start->set_interest_threshold(1e6);  // rated, never acted on
  if (goal) {
    start->mutable_goal()->set_x_m(5.0);
    start->mutable_goal()->set_y_m(5.0);
  }
  double total_blobs = 0;
  for (auto _ : state) {
    BehaviorOrRejection made = MakeExecutiveBehavior(command, setup, (*perception)->interest_options());
    if (!made.behavior) {
      state.SkipWithError(made.message.c_str());
      return;
    }
    compute_ms = -1.0;
    const Outcome outcome = made.behavior->Run(context);
    if (compute_ms < 0.0) {
      state.SkipWithError(("the cycle did not complete: " + outcome.message).c_str());
      return;
    }
    state.SetIterationTime(compute_ms / 1000.0);
    total_blobs += blobs;
  }
  state.counters["samples_seen"] = total_blobs / static_cast<double>(state.iterations());
}

void BM_ExecutiveCycleRoam(benchmark::State& state) { RunCycles(state, false); }
void BM_ExecutiveCycleGoal(benchmark::State& state) { RunCycles(state, true); }
BENCHMARK(BM_ExecutiveCycleRoam)->Unit(benchmark::kMillisecond)->UseManualTime()->MinTime(2.0);
BENCHMARK(BM_ExecutiveCycleGoal)->Unit(benchmark::kMillisecond)->UseManualTime()->MinTime(2.0);

}  // namespace
}  // namespace rover

BENCHMARK_MAIN();
