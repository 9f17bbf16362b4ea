// State estimation on one core: Zhang's registration of the thesis's case (two maps of one scene
// 10 deg apart, figs. 3.12-3.14) at 700 and 12,600 points, both error metrics; the correspondence
// registration of tracked features; and one estimator step (a 700-point registration and the EKF
// update). Run: build/bin/estimation_bench --benchmark_repetitions=9 --benchmark_report_aggregates_only=true
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <benchmark/benchmark.h>

#include "rover_server/estimation/correspondence_registration.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/estimation/icp_registration.h"
#include "rover_server/estimation/pose_estimator.h"
#include "tests/support/terrain_cloud.h"

namespace rover {
namespace {

using testing::TerrainCloud;

Eigen::Isometry3d Yaw(double x, double yaw_deg) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(yaw_deg * 3.14159265358979 / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation().x() = x;
  return t;
}

// A second sampling of the same ground, seen from the rover turned 8.26 deg (the thesis's measured
// turn), 2 mm noise; the guess is the commanded 10 deg.
void BM_RegisterThesisCase(benchmark::State& state, proto::ErrorMetric metric) {
  const int n = static_cast<int>(state.range(0));
  const std::vector<Eigen::Vector3f> target = TerrainCloud(n, 1);
  std::vector<Eigen::Vector3f> source = TerrainCloud(n, 2);
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.002f);
  const Eigen::Isometry3f to_source = Yaw(0.01, 8.26).inverse().cast<float>();
  for (Eigen::Vector3f& p : source) p = to_source * p + Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
  proto::RegistrationOptions options = DefaultRegistrationOptions();
  options.set_metric(metric);
  int iterations = 0;
  for (auto _ : state) {
    IcpRegistration registration(options, target);  // the k-d tree is part of the cost
    const RegistrationResult r = registration.Register(source, Yaw(0.0, 10.0));
    iterations = r.iterations;
    benchmark::DoNotOptimize(r.motion.T);
  }
  state.counters["iterations"] = iterations;
}
BENCHMARK_CAPTURE(BM_RegisterThesisCase, point_to_point, proto::POINT_TO_POINT)->Arg(700)->Arg(12600)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_RegisterThesisCase, point_to_plane, proto::POINT_TO_PLANE)->Arg(700)->Arg(12600)->Unit(benchmark::kMillisecond);

void BM_RegisterTrackedFeatures(benchmark::State& state) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Isometry3d truth = Yaw(0.16, 2.0);
  std::vector<Eigen::Vector3f> source, target;
  for (int i = 0; i < 150; ++i) {
    const Eigen::Vector3d p(1.0 + 0.6 * u(rng), u(rng), 0.05 * u(rng));
    source.push_back(p.cast<float>());
    target.push_back((truth * p + (i % 5 == 0 ? Eigen::Vector3d(0.2, 0.1, 0) : Eigen::Vector3d::Zero())).cast<float>());
  }
  const proto::CorrespondenceOptions options = DefaultEstimationOptions().correspondences();
  for (auto _ : state) benchmark::DoNotOptimize(RegisterCorrespondences(source, target, options).motion.T);
}
BENCHMARK(BM_RegisterTrackedFeatures)->Unit(benchmark::kMicrosecond);

// One estimator step as the rover runs it after a 20 cm move: a 700-point map registered against
// the previous one, fused into the EKF.
void BM_EstimatorStep700(benchmark::State& state) {
  const std::vector<Eigen::Vector3f> first = TerrainCloud(700, 5);
  std::vector<Eigen::Vector3f> second = TerrainCloud(700, 6);
  const Eigen::Isometry3f to_second = Yaw(0.17, 0.5).inverse().cast<float>();
  for (Eigen::Vector3f& p : second) p = to_second * p;
  proto::EstimationOptions options = DefaultEstimationOptions();
  for (auto _ : state) {
    state.PauseTiming();
    PoseEstimator estimator(options, {});
    estimator.ApplyTerrainMap(first);
    state.ResumeTiming();
    estimator.ApplyOdometry(0.2, 0.0);
    benchmark::DoNotOptimize(estimator.ApplyTerrainMap(second).fused);
  }
}
BENCHMARK(BM_EstimatorStep700)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rover

BENCHMARK_MAIN();
