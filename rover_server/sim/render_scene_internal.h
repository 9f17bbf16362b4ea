#pragma once

// RenderScene's prepared world, shared by the renderer's files (each builds or reads one part of
// it). Internal to rover_sim_cameras.

#include <algorithm>
#include <cmath>
#include <vector>

#include "rover_server/sim/render_height_grid.h"
#include "rover_server/sim/render_math.h"
#include "rover_server/sim/render_noise.h"
#include "rover_server/sim/render_rocks.h"
#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/render_shadows.h"
#include "rover_server/sim/render_textures.h"

namespace rover {

struct RenderScene::Impl {
  render::HeightGrid terrain;
  render::ShadowMask ground_sun;   // fraction of sun past the rocks, world-static
  render::MipTexture soil_detail;  // fine grain, mean 1, tiled
  float soil_texel_m = 0.002f;
  float inv_soil_texel_m = 500.0f;
  render::NoiseVolume rock_noise{0x5eed0fa11ull};
  std::vector<render::RockRender> rocks;
  render::V3 sun{0, 0, 1};
  float yard_x = 0, yard_y = 0;

  // The rocks and their shadow on the ground (again after a rock is taken).
  void BuildRocks(const SimWorld& world);

  class Frame;  // one Trace call (render_frame.cc)

  // Ground shading (render_ground_shading.h): the soil lit by the sun past the rocks, with the
  // overlay's paint and the rover's shadow when there is one.
  float ShadeGround(render::V3 p, const render::GroundSample& ground, float footprint_m, render::V3 view_dir,
                    const Lighting& lighting, const SceneOverlay* overlay) const;
  // ShadeGround without an overlay, inlined into the common per-pixel path.
  inline __attribute__((always_inline)) float ShadeGroundInline(render::V3 p, const render::GroundSample& ground,
                                                                float footprint_m, render::V3 view_dir,
                                                                const Lighting& lighting) const;
  // A rock's solid texture, bumped normal and shadows from its occluders (render_rocks.cc).
  float ShadeRock(const render::RockRender& rock, render::V3 p, float footprint_m, render::V3 view_dir,
                  const Lighting& lighting) const;
};

inline float RenderScene::Impl::ShadeGroundInline(render::V3 p, const render::GroundSample& ground, float footprint_m,
                                                  render::V3 view_dir, const Lighting& lighting) const {
  using render::Dot;
  using render::V3;
  const float inv_len = 1.0f / std::sqrt(1.0f + ground.gx * ground.gx + ground.gy * ground.gy);
  const V3 n{-ground.gx * inv_len, -ground.gy * inv_len, inv_len};
  const float cos_view = std::max(0.05f, std::abs(Dot(n, view_dir)));
  const float texels = footprint_m * inv_soil_texel_m / cos_view;  // the long axis of the ray's footprint
  // Far away the footprint covers the whole tile: its mean, without texel coordinates that overflow.
  const float detail = texels < 2048.0f ? soil_detail.Sample(p.x * inv_soil_texel_m, p.y * inv_soil_texel_m, texels)
                                        : soil_detail.mean();
  const float direct = std::max(0.0f, Dot(n, sun)) * ground_sun.Sample(p.x, p.y);
  return ground.albedo * detail * (lighting.ambient + direct);
}

}  // namespace rover
