// Costs of the yard's physics: MicroArm-I FK and Jacobian (the console's 3D view and the arm
// routines call them per frame / per step), one bang-bang drive increment with its collision and
// slip model, and a whole 48-forward roaming run.
#include <benchmark/benchmark.h>

#include "common/kinematics/micro_arm_kinematics.h"
#include "common/options/options_loader.h"
#include "rover_server/sim/roaming_eval.h"
#include "rover_server/sim/sim_drive.h"
#include "rover_server/sim/world.h"

namespace {

const rover::SimWorld& RoamingYard() {
  static const rover::SimWorld world =
      std::move(rover::SimWorld::LoadFile(rover::DefaultDeployDir() + "/worlds/roaming_yard.textproto")).value();
  return world;
}

void BM_MicroArmForwardKinematics(benchmark::State& state) {
  const rover::MicroArmKinematics k;
  rover::MicroArmJoints q{1.5, 0.3, 1.2, -0.4, 0.2};
  for (auto _ : state) {
    benchmark::DoNotOptimize(k.T05(q));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_MicroArmForwardKinematics);

void BM_MicroArmPositionJacobian(benchmark::State& state) {
  const rover::MicroArmKinematics k;
  rover::MicroArmJoints q{1.5, 0.3, 1.2, -0.4, 0.2};
  for (auto _ : state) {
    benchmark::DoNotOptimize(k.PositionJacobian(rover::ArmTool::kGripperScoop, q));
    q[0] += 1e-9;
  }
}
BENCHMARK(BM_MicroArmPositionJacobian);

// One 20 cm increment (50 steps of 0.1 s) in the roaming yard, reset to the start each time.
void BM_SimDriveForwardIncrement(benchmark::State& state) {
  rover::SimClock clock;
  rover::SimDrive drive(&RoamingYard(), &clock, rover::DefaultSimDriveOptions());
  const rover::Pose2 start = RoamingYard().start_pose();
  for (auto _ : state) {
    drive.SetTruePose(start);
    benchmark::DoNotOptimize(drive.Forward(5.0));
  }
}
BENCHMARK(BM_SimDriveForwardIncrement);

void BM_RoamingRun(benchmark::State& state) {
  std::uint64_t seed = 1;
  for (auto _ : state) {
    benchmark::DoNotOptimize(rover::RunRoaming(RoamingYard(), rover::DefaultSimDriveOptions(), seed++));
  }
}
BENCHMARK(BM_RoamingRun)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
