#pragma once

// Ground shading under an overlay: the soil's albedo and fine grain, lit by the sun past the
// rocks, with the overlay's paint (goal markers, the calibration mat) and the rover body's
// shadow. Inline, for render_frame.cc's per-pixel loop (the sky camera shades every ground pixel
// through it). Internal to rover_sim_cameras.

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "rover_server/sim/render_scene_internal.h"
#include "rover_server/sim/rover_body.h"

namespace rover {

inline float RenderScene::Impl::ShadeGround(render::V3 p, const render::GroundSample& ground, float footprint_m,
                                            render::V3 view_dir, const Lighting& lighting,
                                            const SceneOverlay* overlay) const {
  using render::Clamp01;
  using render::Dot;
  using render::Normalized;
  using render::Smoothstep;
  using render::V3;
  if (!overlay) return ShadeGroundInline(p, ground, footprint_m, view_dir, lighting);
  const V3 n = Normalized({-ground.gx, -ground.gy, 1.0f});
  const float cos_view = std::max(0.05f, std::abs(Dot(n, view_dir)));
  const float footprint = footprint_m / cos_view;  // the long axis of the ray's footprint
  float albedo = ground.albedo;
  const float texels = footprint * inv_soil_texel_m;
  // Far away the footprint covers the whole tile: its mean, without texel coordinates that overflow.
  albedo *= texels < 2048.0f ? soil_detail.Sample(p.x * inv_soil_texel_m, p.y * inv_soil_texel_m, texels)
                             : soil_detail.mean();
  float sun_fraction = ground_sun.Sample(p.x, p.y);
  if (overlay) {
    auto disc = [footprint](float dist, float radius) {
      return Smoothstep(radius + 0.5f * footprint, radius - 0.5f * footprint, dist);
    };
    for (const Eigen::Vector2d& goal : overlay->goals_xy_m) {
      const float dist = std::hypot(p.x - static_cast<float>(goal.x()), p.y - static_cast<float>(goal.y()));
      if (dist > kGoalMarkerOuterRadiusM + footprint) continue;
      const float paint = Clamp01(disc(dist, kGoalMarkerOuterRadiusM) - disc(dist, kGoalMarkerInnerRadiusM) +
                                  disc(dist, kGoalMarkerDotRadiusM));
      albedo += (0.9f - albedo) * paint;
    }
    if (overlay->show_dot_mat) {
      const float c = std::cos(static_cast<float>(overlay->T_world_mat.yaw_rad));
      const float s = std::sin(static_cast<float>(overlay->T_world_mat.yaw_rad));
      const float dx = p.x - static_cast<float>(overlay->T_world_mat.x_m);
      const float dy = p.y - static_cast<float>(overlay->T_world_mat.y_m);
      const float u = c * dx + s * dy, v = -s * dx + c * dy;
      const float spacing = static_cast<float>(overlay->mat_spacing_m);
      const float half_u = 0.5f * (overlay->mat_cols - 1) * spacing + static_cast<float>(overlay->mat_border_m);
      const float half_v = 0.5f * (overlay->mat_rows - 1) * spacing + static_cast<float>(overlay->mat_border_m);
      const float cover = disc(std::abs(u), half_u) * disc(std::abs(v), half_v);
      if (cover > 0.0f) {
        const float cu = u / spacing + 0.5f * (overlay->mat_cols - 1);
        const float cv = v / spacing + 0.5f * (overlay->mat_rows - 1);
        const float iu = std::clamp(std::round(cu), 0.0f, static_cast<float>(overlay->mat_cols - 1));
        const float iv = std::clamp(std::round(cv), 0.0f, static_cast<float>(overlay->mat_rows - 1));
        const float du = (cu - iu) * spacing, dv = (cv - iv) * spacing;
        const float dot = disc(std::sqrt(du * du + dv * dv), 0.5f * static_cast<float>(overlay->mat_dot_diameter_m));
        const float mat_albedo = 0.03f + (0.9f - 0.03f) * dot;
        albedo += (mat_albedo - albedo) * cover;
      }
    }
    if (overlay->show_rover && sun_fraction > 0.0f) {
      // The body's shadow: the sun ray from p through the rover's box.
      const Eigen::Matrix3d& r = overlay->T_world_rover.linear();
      const Eigen::Vector3d q = r.transpose() * (Eigen::Vector3d(p.x, p.y, p.z) - overlay->T_world_rover.translation());
      const Eigen::Vector3d s = r.transpose() * Eigen::Vector3d(sun.x, sun.y, sun.z);
      double lo = 0.0, hi = 1e9;
      const double mins[3] = {-0.5 * lsr::kBodyLengthM, -0.5 * lsr::kBodyWidthM, lsr::kBodyBottomZM};
      const double maxs[3] = {0.5 * lsr::kBodyLengthM, 0.5 * lsr::kBodyWidthM, lsr::kBodyTopZM};
      for (int a = 0; a < 3 && lo <= hi; ++a) {
        if (std::abs(s[a]) < 1e-12) {
          if (q[a] < mins[a] || q[a] > maxs[a]) hi = -1.0;
          continue;
        }
        double ta = (mins[a] - q[a]) / s[a], tb = (maxs[a] - q[a]) / s[a];
        if (ta > tb) std::swap(ta, tb);
        lo = std::max(lo, ta);
        hi = std::min(hi, tb);
      }
      if (lo <= hi) sun_fraction = 0.0f;
    }
  }
  const float direct = std::max(0.0f, Dot(n, sun)) * sun_fraction;
  return albedo * (lighting.ambient + direct);
}

}  // namespace rover
