// The whole sample segmentation of one stereo pair (thesis 3.5: texture, edges, their
// correlation, gap filling, blobs, each centroid matched in the right image and triangulated),
// on a rendered pair of the sample field with stones in the workspace. Target: <= 3 ms on one core.
#include <benchmark/benchmark.h>

#include "common/options/options_loader.h"
#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/segmentation/sample_segmenter.h"
#include "rover_server/segmentation/segmentation_options.h"
#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

struct Pair {
  cv::Mat left, right;
};

Pair RenderedPair(int stones) {
  proto::World w;
  w.set_name("segmentation_bench");
  w.set_size_x_m(4.0);
  w.set_size_y_m(4.0);
  w.mutable_sun()->set_azimuth_deg(140.0);
  w.mutable_sun()->set_elevation_deg(50.0);
  w.set_start_x_m(1.0);
  w.set_start_y_m(2.0);
  for (int k = 0; k < stones; ++k) {
    proto::Rock* r = w.add_rocks();
    r->set_x_m(1.45 + 0.08 * (k % 2));
    r->set_y_m(2.1 - 0.1 * k);
    r->set_radius_x_m(0.018);
    r->set_radius_y_m(0.016);
    r->set_radius_z_m(0.012);
    r->set_embed_m(0.003);
    r->set_sample(true);
  }
  auto world = SimWorld::FromProto(w);
  auto renderer = StereoRenderer::Create(*world, DefaultSimStereoOptions());
  const StereoRender render =
      (*renderer)->Render(PoseOnTerrain(*world, Pose2{1.0, 2.0, 0.0}), StereoResolution::kSubsampled, 1);
  return {render.left.image.clone(), render.right.image.clone()};
}

void BM_SegmentPair(benchmark::State& state) {
  const Pair pair = RenderedPair(static_cast<int>(state.range(0)));
  auto rig = ReadStereoRigYaml(DefaultDeployDir() + "/calibration/sim_stereo_256x243.yml");
  CalibratedGeometry geometry(*rig);
  geometry.CacheWholePixelRays();
  auto segmenter = SampleSegmenter::Create(DefaultSegmentationOptions(), &geometry);
  if (!segmenter.ok()) {
    state.SkipWithError(segmenter.status().message().c_str());
    return;
  }
  Segmentation seg;
  for (auto _ : state) {
    if (!segmenter->Segment(pair.left, pair.right, &seg).ok()) state.SkipWithError("segmentation failed");
    benchmark::DoNotOptimize(seg.blobs.data());
  }
  state.counters["samples"] = seg.sample_count();
  state.counters["blobs"] = static_cast<double>(seg.blobs.size());
}
BENCHMARK(BM_SegmentPair)->Arg(0)->Arg(1)->Arg(4)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rover

BENCHMARK_MAIN();
