// MicroArm-I closed-form inverse kinematics (appendix A.2) against the forward chain it inverts,
// per tool, over a fixed set of reachable poses. Target: IK <= 2 us a call.
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "common/kinematics/micro_arm_ik.h"

namespace rover {
namespace {

std::vector<IkRequest> Requests(ArmTool tool) {
  const MicroArmKinematics k;
  const MicroArmIkLimits limits = MicroArmIkLimits::Thesis();
  std::mt19937 rng(5);
  std::vector<IkRequest> out;
  while (out.size() < 1024) {
    MicroArmJoints q;
    for (int j = 0; j < 5; ++j) {
      std::uniform_real_distribution<double> u(limits.joints[j].min_rad, limits.joints[j].max_rad);
      q[j] = u(rng);
    }
    const ToolPose pose = k.Tool(tool, q);
    IkRequest r;
    r.tool = tool;
    r.position_m = pose.position_m;
    r.pointing = pose.pointing;
    r.theta5_rad = q[4];
    out.push_back(r);
  }
  return out;
}

void BM_Ik(benchmark::State& state) {
  const ArmTool tool = static_cast<ArmTool>(state.range(0));
  const std::vector<IkRequest> requests = Requests(tool);
  const MicroArmIk ik;
  std::size_t i = 0;
  for (auto _ : state) {
    IkResult r = ik.Solve(requests[i++ & 1023]);
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(ArmToolName(tool));
}
BENCHMARK(BM_Ik)->Arg(static_cast<int>(ArmTool::kGripperScoop))->Arg(static_cast<int>(ArmTool::kAbrader))
    ->Arg(static_cast<int>(ArmTool::kMicroCamera));

// The peer in the same run: one forward evaluation of the same tool (T01..T45 and the tool point).
void BM_Fk(benchmark::State& state) {
  const MicroArmKinematics k;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<MicroArmJoints> qs(1024);
  for (auto& q : qs) q = {1.5 + u(rng), u(rng), 1.5 + u(rng), u(rng), 0.5 + 0.5 * u(rng)};
  std::size_t i = 0;
  for (auto _ : state) {
    ToolPose p = k.Tool(ArmTool::kGripperScoop, qs[i++ & 1023]);
    benchmark::DoNotOptimize(p);
  }
}
BENCHMARK(BM_Fk);

}  // namespace
}  // namespace rover

BENCHMARK_MAIN();
