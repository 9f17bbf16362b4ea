// One stereo pair (both images, 3D points, ranges and ids) of the simulated navigation cameras on
// roaming_yard, single-threaded. Target: the 256x243 pair in <= 10 ms median on one core.
//   build/bin/sim_render_bench --benchmark_repetitions=9 --benchmark_report_aggregates_only=true
#include <cstdio>
#include <cstdlib>
#include <memory>

#include <benchmark/benchmark.h>

#include "common/options/options_loader.h"
#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/sim_sky_camera.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

struct Fixture {
  Fixture() {
    StatusOr<SimWorld> loaded = SimWorld::LoadFile(DefaultDeployDir() + "/worlds/roaming_yard.textproto");
    if (!loaded.ok()) {
      std::fprintf(stderr, "%s\n", loaded.status().message().c_str());
      std::exit(1);
    }
    world = std::make_unique<SimWorld>(std::move(loaded).value());
    scene = std::make_shared<RenderScene>(*world);
    renderer = std::move(StereoRenderer::Create(scene, DefaultSimStereoOptions())).value();
    // The start pose looks across the yard's diagonal: rocks near and far, and the horizon.
    T_world_rover = PoseOnTerrain(*world, world->start_pose());
  }
  std::unique_ptr<SimWorld> world;
  std::shared_ptr<RenderScene> scene;
  std::unique_ptr<StereoRenderer> renderer;
  Eigen::Isometry3d T_world_rover;
};

Fixture& Shared() {
  static Fixture fixture;
  return fixture;
}

void RenderPair(benchmark::State& state, StereoResolution resolution) {
  Fixture& f = Shared();
  StereoRender out;
  f.renderer->Render(f.T_world_rover, resolution, 1, &out);  // allocates buffers, builds lazy grids
  std::uint64_t seed = 1;
  for (auto _ : state) {
    f.renderer->Render(f.T_world_rover, resolution, ++seed, &out);
    benchmark::DoNotOptimize(out.left.image.data);
    benchmark::DoNotOptimize(out.right.image.data);
  }
  state.counters["pixels"] = 2.0 * out.left.image.total();
}

void BM_StereoPair_256x243(benchmark::State& state) { RenderPair(state, StereoResolution::kSubsampled); }
void BM_StereoPair_512x486(benchmark::State& state) { RenderPair(state, StereoResolution::kFull); }

void BM_SkyCamera_640x480(benchmark::State& state) {
  Fixture& f = Shared();
  auto sky = std::move(SimSkyCamera::Create(*f.world, f.scene, DefaultSimSkyCameraOptions(), nullptr)).value();
  const SceneOverlay overlay = sky->DefaultOverlay(f.T_world_rover);
  std::uint64_t seed = 1;
  for (auto _ : state) {
    cv::Mat image = sky->Render(overlay, ++seed);
    benchmark::DoNotOptimize(image.data);
  }
}

BENCHMARK(BM_StereoPair_256x243)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StereoPair_512x486)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SkyCamera_640x480)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rover

BENCHMARK_MAIN();
