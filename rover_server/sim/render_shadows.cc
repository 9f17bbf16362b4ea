#include "rover_server/sim/render_shadows.h"

namespace rover {
namespace render {

void ShadowMask::Finish() {
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (fine[static_cast<std::size_t>(j) * nx + i] == 255) continue;
      for (int dj = -1; dj <= 0; ++dj) {
        for (int di = -1; di <= 0; ++di) {
          const int ci = std::max(0, i + di), cj = std::max(0, j + dj);
          shaded_block[static_cast<std::size_t>(cj / kBlock) * bx + ci / kBlock] = 1;
        }
      }
    }
  }
}

void BuildGroundShadow(const std::vector<RockRender>& rocks, const HeightGrid& terrain, V3 sun, ShadowMask* mask) {
  ShadowMask& ground_sun = *mask;
  const double cell = 0.005;
  const double sun_z = std::max(0.05f, sun.z);
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
  bool any = false;
  auto bounds = [&](const RockRender& r, double* x0, double* y0, double* x1, double* y1) {
    const double drop = r.center.z - terrain.z_min;
    const double sx = r.center.x - sun.x * drop / sun_z, sy = r.center.y - sun.y * drop / sun_z;
    const double reach = r.bound_radius / sun_z + 0.02;
    *x0 = std::min<double>(r.center.x - r.bound_radius, sx - reach);
    *x1 = std::max<double>(r.center.x + r.bound_radius, sx + reach);
    *y0 = std::min<double>(r.center.y - r.bound_radius, sy - reach);
    *y1 = std::max<double>(r.center.y + r.bound_radius, sy + reach);
  };
  for (const RockRender& r : rocks) {
    double x0, y0, x1, y1;
    bounds(r, &x0, &y0, &x1, &y1);
    min_x = any ? std::min(min_x, x0) : x0;
    min_y = any ? std::min(min_y, y0) : y0;
    max_x = any ? std::max(max_x, x1) : x1;
    max_y = any ? std::max(max_y, y1) : y1;
    any = true;
  }
  if (!any) {
    ground_sun.Init(0, 0, cell, cell, cell);
    ground_sun.Finish();
    return;
  }
  ground_sun.Init(min_x, min_y, max_x, max_y, cell);
  for (const RockRender& r : rocks) {
    double x0, y0, x1, y1;
    bounds(r, &x0, &y0, &x1, &y1);
    const int i0 = std::max(0, static_cast<int>((x0 - ground_sun.x0) / cell));
    const int i1 = std::min(ground_sun.nx - 1, static_cast<int>((x1 - ground_sun.x0) / cell) + 1);
    const int j0 = std::max(0, static_cast<int>((y0 - ground_sun.y0) / cell));
    const int j1 = std::min(ground_sun.ny - 1, static_cast<int>((y1 - ground_sun.y0) / cell) + 1);
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        const float x = static_cast<float>(ground_sun.NodeX(i)), y = static_cast<float>(ground_sun.NodeY(j));
        const V3 p{x, y, terrain.Sample(x, y).h};
        std::uint8_t& lit = ground_sun.fine[static_cast<std::size_t>(j) * ground_sun.nx + i];
        const float fraction = RockSunFraction(r, p, sun, static_cast<float>(cell));
        lit = std::min<std::uint8_t>(lit, static_cast<std::uint8_t>(std::lround(fraction * 255.0f)));
      }
    }
  }
  ground_sun.Finish();
}

}  // namespace render
}  // namespace rover
