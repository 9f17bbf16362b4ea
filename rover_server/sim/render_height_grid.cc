#include "rover_server/sim/render_height_grid.h"

#include <algorithm>
#include <limits>

#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace render {

bool HeightGrid::Slab(V3 o, V3 d, float* t_enter, float* t_exit) const {
  const float x1 = x0 + cell * (nx - 1), y1 = y0 + cell * (ny - 1);
  float lo = 0.0f, hi = std::numeric_limits<float>::infinity();
  const float origin[2] = {o.x, o.y}, dir[2] = {d.x, d.y}, mins[2] = {x0, y0}, maxs[2] = {x1, y1};
  for (int a = 0; a < 2; ++a) {
    if (std::abs(dir[a]) < 1e-12f) {
      if (origin[a] < mins[a] || origin[a] > maxs[a]) return false;
      continue;
    }
    float ta = (mins[a] - origin[a]) / dir[a], tb = (maxs[a] - origin[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    lo = std::max(lo, ta);
    hi = std::min(hi, tb);
  }
  *t_enter = lo;
  *t_exit = hi;
  return lo <= hi;
}

bool HeightGrid::IntersectGeneral(V3 o, V3 d, float* t_hit, GroundSample* at_hit) const {
  constexpr float kTolM = 2e-5f;
  constexpr float kMaxNewtonStepM = 0.08f;
  const float dxy2 = d.x * d.x + d.y * d.y;
  auto f_at = [&](float t, GroundSample* g) {
    *g = Sample(o.x + t * d.x, o.y + t * d.y);
    return o.z + t * d.z - g->h;
  };
  const float plane_t = d.z < 0.0f ? o.z / -d.z : std::numeric_limits<float>::infinity();
  float t_enter, t_exit;
  const bool crosses_grid = Slab(o, d, &t_enter, &t_exit);
  auto plane_hit = [&](float t) {
    *t_hit = t;
    *at_hit = GroundSample{};
    at_hit->albedo = outside_albedo;
    return true;
  };
  if (!crosses_grid) return plane_t > 0.0f && std::isfinite(plane_t) ? plane_hit(plane_t) : false;
  if (plane_t < t_enter && o.z > 0.0f) return plane_hit(plane_t);
  const float rate = -d.z + lipschitz * std::sqrt(dxy2);  // the fastest the ray can close on the surface
  float t = t_enter;
  if (o.z + t * d.z > z_max) {
    if (d.z >= 0.0f) return false;
    t = std::max(t, (o.z - z_max) / -d.z);
  }
  if (rate > 1e-9f) {
    GroundSample g;
    for (int step = 0; step < 256 && t <= t_exit; ++step) {
      float f = f_at(t, &g);
      if (f <= kTolM) {  // reached (or, by rounding, just passed) the surface
        *t_hit = std::max(t, 0.0f);
        *at_hit = g;
        return true;
      }
      // Newton from above while its step is short: it cannot then jump over a bump, and it
      // converges in two or three steps where marching alone would crawl.
      float slope = d.z - (g.gx * d.x + g.gy * d.y);
      for (int k = 0; k < 6 && slope < 0.0f && f < kMaxNewtonStepM * -slope; ++k) {
        const float tn = t - f / slope;
        GroundSample gn;
        const float fn = f_at(tn, &gn);
        if (std::abs(fn) <= kTolM) {
          *t_hit = tn;
          *at_hit = gn;
          return true;
        }
        if (fn > 0.0f) {
          t = tn;
          f = fn;
          g = gn;
          slope = d.z - (g.gx * d.x + g.gy * d.y);
          continue;
        }
        // Overshot: the root is bracketed in [t, tn]. Illinois regula falsi.
        float ta = t, fa = f, tb = tn, fb = fn;
        int side = 0;
        float tm = tn;
        GroundSample gm = gn;
        for (int it = 0; it < 40; ++it) {
          tm = (ta * fb - tb * fa) / (fb - fa);
          const float fm = f_at(tm, &gm);
          if (std::abs(fm) <= kTolM || tb - ta < 1e-7f * tb) break;
          if (fm > 0.0f) {
            ta = tm;
            fa = fm;
            if (side == 1) fb *= 0.5f;
            side = 1;
          } else {
            tb = tm;
            fb = fm;
            if (side == -1) fa *= 0.5f;
            side = -1;
          }
        }
        *t_hit = tm;
        *at_hit = gm;
        return true;
      }
      t += f / rate;
    }
  }
  if (plane_t >= t_exit && std::isfinite(plane_t)) return plane_hit(plane_t);
  return false;
}

namespace {

// Weight of the real relief at (x, y): 1 within the exact margin of the yard, falling smoothly to 0
// across the fade band, so the rendered ground joins the flat plain without a step.
double ReliefWeight(double x, double y, double size_x, double size_y) {
  const double m = RenderScene::kExactTerrainMarginM;
  const double dx = std::max({-m - x, x - (size_x + m), 0.0});
  const double dy = std::max({-m - y, y - (size_y + m), 0.0});
  const double d = std::hypot(dx, dy);
  if (d <= 0.0) return 1.0;
  const double t = std::min(1.0, d / RenderScene::kTerrainFadeM);
  return 1.0 - t * t * (3.0 - 2.0 * t);
}

}  // namespace

void BuildTerrainGrid(const SimWorld& world, HeightGrid* grid) {
  HeightGrid& terrain = *grid;
  constexpr double kExactTerrainMarginM = RenderScene::kExactTerrainMarginM;
  const double margin = kExactTerrainMarginM + RenderScene::kTerrainFadeM;
  // Cell size from the relief's curvature: bilinear interpolation errs by at most
  // cell^2 / 8 (|Hxx| + |Hyy|), held under 0.05 mm so rendered points sit on SimWorld's ground.
  // A gentle yard gets a coarse grid that stays in cache; pits get a fine one.
  constexpr double kProbeM = 0.02, kMaxErrorM = 5e-5;
  double max_curvature = 1e-6;
  const int probe_x = static_cast<int>(std::ceil((world.size_x_m() + 2 * kExactTerrainMarginM) / kProbeM));
  const int probe_y = static_cast<int>(std::ceil((world.size_y_m() + 2 * kExactTerrainMarginM) / kProbeM));
  std::vector<double> probe(static_cast<std::size_t>(probe_x + 1) * (probe_y + 1));
  for (int j = 0; j <= probe_y; ++j) {
    for (int i = 0; i <= probe_x; ++i) {
      probe[static_cast<std::size_t>(j) * (probe_x + 1) + i] =
          world.GroundHeight(-kExactTerrainMarginM + i * kProbeM, -kExactTerrainMarginM + j * kProbeM);
    }
  }
  auto at = [&](int i, int j) { return probe[static_cast<std::size_t>(j) * (probe_x + 1) + i]; };
  for (int j = 1; j < probe_y; ++j) {
    for (int i = 1; i < probe_x; ++i) {
      const double hxx = at(i + 1, j) - 2 * at(i, j) + at(i - 1, j);
      const double hyy = at(i, j + 1) - 2 * at(i, j) + at(i, j - 1);
      max_curvature = std::max(max_curvature, (std::abs(hxx) + std::abs(hyy)) / (kProbeM * kProbeM));
    }
  }
  const double extent = std::max(world.size_x_m(), world.size_y_m()) + 2.0 * margin;
  const double cell = std::clamp(std::sqrt(8.0 * kMaxErrorM / max_curvature), std::max(0.004, extent / 3000.0), 0.04);
  terrain.Init(-margin, -margin, world.size_x_m() + margin, world.size_y_m() + margin, cell);
  float z_min = 0.0f, z_max = 0.0f;
  for (int j = 0; j < terrain.ny; ++j) {
    const double y = terrain.NodeY(j);
    for (int i = 0; i < terrain.nx; ++i) {
      const double x = terrain.NodeX(i);
      const double w = ReliefWeight(x, y, world.size_x_m(), world.size_y_m());
      const float h = w > 0.0 ? static_cast<float>(w * world.GroundHeight(x, y)) : 0.0f;
      terrain.HeightAt(i, j) = h;
      z_min = std::min(z_min, h);
      z_max = std::max(z_max, h);
    }
  }
  float max_slope = 0.0f;
  for (int j = 0; j + 1 < terrain.ny; ++j) {
    for (int i = 0; i + 1 < terrain.nx; ++i) {
      // Within a bilinear cell |grad| is largest at a corner.
      const float h00 = terrain.HeightAt(i, j), h10 = terrain.HeightAt(i + 1, j);
      const float h01 = terrain.HeightAt(i, j + 1), h11 = terrain.HeightAt(i + 1, j + 1);
      const float sx = std::max(std::abs(h10 - h00), std::abs(h11 - h01));
      const float sy = std::max(std::abs(h01 - h00), std::abs(h11 - h10));
      max_slope = std::max(max_slope, std::hypot(sx, sy) * terrain.inv_cell);
    }
  }
  terrain.z_min = z_min - 1e-4f;
  terrain.z_max = z_max + 1e-4f;
  terrain.lipschitz = max_slope * 1.05f + 1e-3f;
}

}  // namespace render
}  // namespace rover
