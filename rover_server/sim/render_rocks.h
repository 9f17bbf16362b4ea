#pragma once

// The rocks as the renderer sees them: ellipsoids yawed about z, with their solid texture's frame
// and the rocks that can shadow them. Internal to rover_sim_cameras.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "rover_server/sim/render_math.h"

namespace rover {

class SimWorld;

namespace render {

struct RockRender {
  std::uint32_t id = 0;
  V3 center{};
  float cos_yaw = 1, sin_yaw = 0;
  V3 inv_radii{};
  float min_radius = 0;
  float bound_radius = 0;  // of the bounding sphere about the centre
  float albedo = 0.3f;
  float inv_texture_scale = 100.0f;
  V3 texture_offset{};
  std::vector<int> occluders;  // rocks that can shadow this one

  // World point -> the rock's unit-sphere frame.
  V3 ToUnit(V3 p) const {
    const V3 q = p - center;
    return {(cos_yaw * q.x + sin_yaw * q.y) * inv_radii.x, (-sin_yaw * q.x + cos_yaw * q.y) * inv_radii.y,
            q.z * inv_radii.z};
  }
  // The rock's unit-sphere frame -> world point.
  V3 FromUnit(V3 u) const {
    const V3 q{u.x / inv_radii.x, u.y / inv_radii.y, u.z / inv_radii.z};
    return V3{cos_yaw * q.x - sin_yaw * q.y, sin_yaw * q.x + cos_yaw * q.y, q.z} + center;
  }
  V3 DirToUnit(V3 d) const {
    return {(cos_yaw * d.x + sin_yaw * d.y) * inv_radii.x, (-sin_yaw * d.x + cos_yaw * d.y) * inv_radii.y,
            d.z * inv_radii.z};
  }
  // The rock's frame in metres (yawed, unscaled): where its solid texture lives.
  V3 ToLocal(V3 p) const {
    const V3 q = p - center;
    return {cos_yaw * q.x + sin_yaw * q.y, -sin_yaw * q.x + cos_yaw * q.y, q.z};
  }
  V3 NormalAt(V3 p) const {
    const V3 u = ToUnit(p);
    const V3 g{u.x * inv_radii.x, u.y * inv_radii.y, u.z * inv_radii.z};  // gradient, rock frame
    return Normalized({cos_yaw * g.x - sin_yaw * g.y, sin_yaw * g.x + cos_yaw * g.y, g.z});
  }
};

// Light fraction reaching `p` along `sun` past one rock: 1 lit, 0 in its umbra, with a soft edge
// as wide as a lamp's penumbra (about 1 deg) and never narrower than `min_edge_m` (anti-aliasing).
inline float RockSunFraction(const RockRender& r, V3 p, V3 sun, float min_edge_m) {
  const V3 o = r.ToUnit(p), d = r.DirToUnit(sun);
  const float dd = Dot(d, d);
  const float tc = -Dot(o, d) / dd;
  if (tc <= 0.0f) return 1.0f;
  const V3 pc = o + d * tc;
  const float h = std::sqrt(Dot(pc, pc));
  constexpr float kPenumbraPerM = 0.018f;
  const float edge_m = std::max(min_edge_m, kPenumbraPerM * tc);
  const float w = edge_m / r.min_radius;
  if (h >= 1.0f + w) return 1.0f;
  return Smoothstep(1.0f - w, 1.0f + w, h);
}

// The world's rocks prepared for rendering, each with the rocks that can shadow it for the sun
// direction `sun` (unit, world frame, towards the sun).
std::vector<RockRender> BuildRockRenders(const SimWorld& world, V3 sun);

}  // namespace render
}  // namespace rover
