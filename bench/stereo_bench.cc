// Terrain-map stereo against OpenCV's StereoBM and StereoSGBM on the real Middlebury "cones"
// pair, one core, same run. Counters report points returned and the fraction off by > 1 px
// among those with ground truth, so speed and accuracy are read side by side.
//   build/bin/stereo_bench --benchmark_repetitions=9 --benchmark_report_aggregates_only=true
//       --benchmark_enable_random_interleaving=true
// (interleaving spreads a shared machine's load over every contestant alike; compare ratios).
// BM_TerrainMapperAgainstStereoBM runs the improved map and StereoBM in turns for a ratio that a
// drifting machine cannot skew.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/camera/stereo_rig.h"
#include "common/options/options_loader.h"
#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/perception/terrain_mapper.h"
#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace {

struct Pair {
  cv::Mat left, right, truth_x4;
};

const Pair& Cones() {
  static const Pair pair = [] {
    const std::string dir = std::string(ROVER_TEST_DATA_DIR) + "/middlebury-cones/";
    Pair p{cv::imread(dir + "left.png", cv::IMREAD_GRAYSCALE), cv::imread(dir + "right.png", cv::IMREAD_GRAYSCALE),
           cv::imread(dir + "disp_left_x4.png", cv::IMREAD_GRAYSCALE)};
    if (p.left.empty() || p.right.empty() || p.truth_x4.empty()) std::abort();
    return p;
  }();
  return pair;
}

// Counts returned pixels with truth and those more than one pixel off.
template <typename DisparityAt>
void Grade(benchmark::State& state, int returned, DisparityAt disparity_at) {
  const Pair& p = Cones();
  int with_truth = 0, bad = 0;
  for (int v = 0; v < p.left.rows; ++v) {
    for (int u = 0; u < p.left.cols; ++u) {
      const float d = disparity_at(u, v);
      const int gt = p.truth_x4.at<unsigned char>(v, u);
      if (!(d > 0.f) || gt == 0) continue;
      ++with_truth;
      bad += std::abs(d - gt / 4.0f) > 1.0f;
    }
  }
  state.counters["points"] = returned;
  state.counters["bad_pct"] = with_truth ? 100.0 * bad / with_truth : 0.0;
}

void BM_OpenCvStereoBM(benchmark::State& state) {
  const Pair& p = Cones();
  auto bm = cv::StereoBM::create(64, 7);
  cv::Mat disparity;
  for (auto _ : state) {
    bm->compute(p.left, p.right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  int returned = 0;
  for (int v = 0; v < disparity.rows; ++v)
    for (int u = 0; u < disparity.cols; ++u) returned += disparity.at<short>(v, u) > 0;
  Grade(state, returned, [&](int u, int v) { return disparity.at<short>(v, u) / 16.0f; });
}

void BM_OpenCvStereoSGBM(benchmark::State& state) {
  const Pair& p = Cones();
  // The usual smoothness penalties for a 5x5 block (8 and 32 x channels x block area).
  auto sgbm = cv::StereoSGBM::create(0, 64, 5, 8 * 25, 32 * 25);
  cv::Mat disparity;
  for (auto _ : state) {
    sgbm->compute(p.left, p.right, disparity);
    benchmark::DoNotOptimize(disparity.data);
  }
  int returned = 0;
  for (int v = 0; v < disparity.rows; ++v)
    for (int u = 0; u < disparity.cols; ++u) returned += disparity.at<short>(v, u) > 0;
  Grade(state, returned, [&](int u, int v) { return disparity.at<short>(v, u) / 16.0f; });
}

// Level 1 in rectified mode, every interesting point dangerous (as rover_lab stereo --rectified).
// state.range(0) == 0: thesis-faithful (full-range search for every point);
// state.range(0) == 1: deploy/presets/stereo_improved.textproto merged over that, read from the
// file so the benchmark measures exactly what the preset ships.
// The options of that map; false (the benchmark skipped with the reason) when the preset fails
// to load.
bool MiddleburyLevel1Options(benchmark::State& state, int variant, rover::proto::TerrainMapOptions* options) {
  *options = rover::RectifiedPairOptions();
  options->set_final_step_px(1);
  if (variant == 1) {
    const rover::Status s = rover::MergeTextProtoFile(
        std::string(ROVER_SOURCE_DIR) + "/deploy/presets/stereo_improved.textproto", options);
    if (!s.ok()) {
      state.SkipWithError(s.message().c_str());
      return false;
    }
  }
  return true;
}

void BM_TerrainMapperLevel1(benchmark::State& state) {
  const Pair& p = Cones();
  rover::proto::TerrainMapOptions options;
  if (!MiddleburyLevel1Options(state, static_cast<int>(state.range(0)), &options)) return;
  auto mapper = rover::TerrainMapper::Create(options);
  rover::RectifiedGeometry geometry;
  rover::TerrainMap map;
  // The map is computed over the last one, as the OpenCV peers write over their output Mat.
  for (auto _ : state) {
    if (!mapper->Compute(p.left, p.right, geometry, {}, &map).ok()) std::abort();
    benchmark::DoNotOptimize(map.points.data());
  }
  cv::Mat d(p.left.size(), CV_32F, cv::Scalar(0));
  for (const auto& pt : map.points) d.at<float>(static_cast<int>(pt.v), static_cast<int>(pt.u)) = pt.disparity();
  Grade(state, static_cast<int>(map.points.size()), [&](int u, int v) { return d.at<float>(v, u); });
  state.counters["interest_ms"] = map.times.interest_ms;
  state.counters["correlation_ms"] = map.times.correlation_ms;
  state.counters["triangulation_ms"] = map.times.triangulation_ms;
}

// StereoBM and the stereo_improved Level 1 map of BM_TerrainMapperLevel1/1 in turns, one call of
// each per iteration (which goes first alternates), each timed on its own. The shared machine's
// speed drifts by tens of percent within a minute, so two benchmarks run one after the other can
// disagree about their ratio from one run to the next; side by side they see the same machine.
// `ratio` is the map's summed time over StereoBM's, `median_ratio` the median of the
// per-iteration ratios.
void BM_TerrainMapperAgainstStereoBM(benchmark::State& state) {
  const Pair& p = Cones();
  rover::proto::TerrainMapOptions options;
  if (!MiddleburyLevel1Options(state, 1, &options)) return;
  auto mapper = rover::TerrainMapper::Create(options);
  auto bm = cv::StereoBM::create(64, 7);
  rover::RectifiedGeometry geometry;
  rover::TerrainMap map;
  cv::Mat disparity;
  using Clock = std::chrono::steady_clock;
  auto run_map = [&] {  // seconds
    const auto t0 = Clock::now();
    if (!mapper->Compute(p.left, p.right, geometry, {}, &map).ok()) std::abort();
    benchmark::DoNotOptimize(map.points.data());
    return std::chrono::duration<double>(Clock::now() - t0).count();
  };
  auto run_bm = [&] {
    const auto t0 = Clock::now();
    bm->compute(p.left, p.right, disparity);
    benchmark::DoNotOptimize(disparity.data);
    return std::chrono::duration<double>(Clock::now() - t0).count();
  };
  // Both warm (buffers grown, pages touched), as a rover's mapper is from its second frame on.
  run_map();
  run_bm();
  double map_s = 0.0, bm_s = 0.0;
  std::vector<double> ratios;
  bool map_first = false;
  for (auto _ : state) {
    map_first = !map_first;
    double m, b;
    if (map_first) {
      m = run_map();
      b = run_bm();
    } else {
      b = run_bm();
      m = run_map();
    }
    map_s += m;
    bm_s += b;
    ratios.push_back(m / b);
  }
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  const double iterations = static_cast<double>(state.iterations());
  state.counters["map_ms"] = 1e3 * map_s / iterations;
  state.counters["stereo_bm_ms"] = 1e3 * bm_s / iterations;
  state.counters["ratio"] = map_s / bm_s;
  state.counters["median_ratio"] = ratios[ratios.size() / 2];
  state.counters["points"] = static_cast<double>(map.points.size());
}

// The rover's own case: a rendered pair of the roaming yard facing a rock field, through the
// simulated cameras' calibration (unrectified, wide-angle), whole pipeline. state.range(0) is the
// final level; state.range(1) 0 = 256x243, 1 = 512x486; state.range(2) 1 = the rover's preset
// (deploy/presets/stereo_sim.textproto with the band measured from the lens, as rover_lab eval
// stereo --measured-band --options runs it), 0 = the thesis's defaults.
void BM_TerrainMapperSimPair(benchmark::State& state) {
  static const auto world = rover::SimWorld::LoadFile(std::string(ROVER_SOURCE_DIR) + "/deploy/worlds/roaming_yard.textproto");
  static const auto renderer = rover::StereoRenderer::Create(*world, rover::DefaultSimStereoOptions());
  const bool full = state.range(1) == 1;
  const auto resolution = full ? rover::StereoResolution::kFull : rover::StereoResolution::kSubsampled;
  const rover::StereoRender render =
      (*renderer)->Render(rover::PoseOnTerrain(*world, {2.4, 1.2, rover::DegToRad(60.0)}), resolution, 7);
  const std::string calib = std::string(ROVER_SOURCE_DIR) + (full ? "/deploy/calibration/sim_stereo_512x486.yml"
                                                                  : "/deploy/calibration/sim_stereo_256x243.yml");
  auto rig = rover::ReadStereoRigYaml(calib);
  if (!rig.ok()) {
    state.SkipWithError(rig.status().message().c_str());
    return;
  }
  rover::proto::TerrainMapOptions options = rover::DefaultTerrainMapOptions();
  options.set_final_step_px(static_cast<std::uint32_t>(state.range(0)));
  if (full) {
    // The same ground and look-ahead at twice the resolution: a step of 16 full-resolution
    // pixels is the thesis's step of 8 at 256x243, so levels are counted from 32.
    options.set_initial_step_px(32);
  }
  rover::CalibratedGeometry geometry(*rig);
  geometry.CacheWholePixelRays();  // as the rover's perception does
  if (state.range(2) == 1) {
    const rover::Status s =
        rover::MergeTextProtoFile(std::string(ROVER_SOURCE_DIR) + "/deploy/presets/stereo_sim.textproto", &options);
    if (!s.ok()) {
      state.SkipWithError(s.message().c_str());
      return;
    }
    options.set_epipolar_band_rows(static_cast<std::uint32_t>(std::ceil(geometry.MaxCurveDeviationPx() + 0.5)));
  }
  auto mapper = rover::TerrainMapper::Create(options);
  rover::DangerRule danger;
  danger.max_range_m = options.danger_distance_m();
  rover::TerrainMap map;
  for (auto _ : state) {
    if (!mapper->Compute(render.left.image, render.right.image, geometry, danger, &map).ok()) std::abort();
    benchmark::DoNotOptimize(map.points.data());
  }
  state.counters["points"] = static_cast<double>(map.points.size());
  state.counters["wavelet_ms"] = map.times.wavelet_ms;
  state.counters["interest_ms"] = map.times.interest_ms;
  state.counters["correlation_ms"] = map.times.correlation_ms;
  state.counters["triangulation_ms"] = map.times.triangulation_ms;
  state.counters["speedup_vs_thesis_7_5s"] = 7500.0 / std::max(1e-6, map.times.total_ms);
}

BENCHMARK(BM_OpenCvStereoBM)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OpenCvStereoSGBM)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TerrainMapperLevel1)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TerrainMapperAgainstStereoBM)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TerrainMapperSimPair)->Args({4, 0, 0})->Args({1, 1, 0})->Args({4, 0, 1})->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one core for every contestant
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
