#include "rover_server/sim/render_scene.h"

#include <memory>

#include "rover_server/sim/render_scene_internal.h"
#include "rover_server/sim/world.h"

// RenderScene's construction and its queries of the prepared world. The parts live in files by
// job: render_math (float vectors, scalar and four-wide), render_noise (value noise),
// render_height_grid (the terrain and its ray intersection), render_textures (mip texture, soil),
// render_rocks and render_shadows (rocks, their shading and shadows), render_ground_shading,
// render_rover (the rover seen from above), render_frame (one Trace call), ray_grid (a camera's
// rays) and sensor_exposure (gain, noise, quantization).

namespace rover {

void RenderScene::Impl::BuildRocks(const SimWorld& world) {
  rocks = render::BuildRockRenders(world, sun);
  render::BuildGroundShadow(rocks, terrain, sun, &ground_sun);
}

RenderScene::RenderScene(const SimWorld& world) : impl_(std::make_unique<Impl>()) {
  sun_world_ = world.SunDirection();
  impl_->sun = render::ToV3(sun_world_);
  impl_->yard_x = static_cast<float>(world.size_x_m());
  impl_->yard_y = static_cast<float>(world.size_y_m());
  render::BuildTerrainGrid(world, &impl_->terrain);
  render::BuildSoil(world, &impl_->terrain, &impl_->soil_detail);
  impl_->BuildRocks(world);
}

RenderScene::~RenderScene() = default;

void RenderScene::RebuildRocks(const SimWorld& world) {
  std::unique_lock<std::shared_mutex> lock(rocks_mutex_);
  impl_->BuildRocks(world);
}

std::optional<double> RenderScene::IntersectGround(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) const {
  float t;
  render::GroundSample g;
  if (!impl_->terrain.Intersect(render::ToV3(origin), render::ToV3(dir), nullptr, &t, &g)) return std::nullopt;
  return static_cast<double>(t);
}

double RenderScene::RenderedGroundHeight(double x_m, double y_m) const {
  return impl_->terrain.Sample(static_cast<float>(x_m), static_cast<float>(y_m)).h;
}

double RenderScene::GroundSunFraction(double x_m, double y_m) const {
  std::shared_lock<std::shared_mutex> lock(rocks_mutex_);
  return impl_->ground_sun.Sample(static_cast<float>(x_m), static_cast<float>(y_m));
}

}  // namespace rover
