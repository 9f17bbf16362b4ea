#pragma once

// The rocks' shadows on the ground, rasterized once per world (rocks and sun do not move).
// Internal to rover_sim_cameras.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "rover_server/sim/render_height_grid.h"
#include "rover_server/sim/render_math.h"
#include "rover_server/sim/render_rocks.h"

namespace rover {
namespace render {

// The rocks' world-static shadow on the ground as 8-bit sun fractions on a fine grid, with a coarse
// map of the blocks that hold any shade: most of the yard is in full sun and skips the fine grid,
// which keeps the per-pixel lookups in cache.
struct ShadowMask {
  static constexpr int kBlock = 16;
  float x0 = 0, y0 = 0, cell = 1, inv_cell = 1;
  int nx = 0, ny = 0, bx = 0, by = 0;
  std::vector<std::uint8_t> fine;
  std::vector<std::uint8_t> shaded_block;

  void Init(double min_x, double min_y, double max_x, double max_y, double cell_m) {
    x0 = static_cast<float>(min_x);
    y0 = static_cast<float>(min_y);
    cell = static_cast<float>(cell_m);
    inv_cell = 1.0f / cell;
    nx = static_cast<int>(std::ceil((max_x - min_x) / cell_m)) + 1;
    ny = static_cast<int>(std::ceil((max_y - min_y) / cell_m)) + 1;
    fine.assign(static_cast<std::size_t>(nx) * ny, 255);
    bx = (nx + kBlock - 1) / kBlock;
    by = (ny + kBlock - 1) / kBlock;
    shaded_block.assign(static_cast<std::size_t>(bx) * by, 0);
  }
  double NodeX(int i) const { return static_cast<double>(x0) + static_cast<double>(cell) * i; }
  double NodeY(int j) const { return static_cast<double>(y0) + static_cast<double>(cell) * j; }
  // Marks blocks whose samples can touch a shaded node (a sample reads its cell's +1 neighbours).
  void Finish();
#if ROVER_RENDER_SSE
  // Sample for four points; all four in open sun (the usual case) costs four byte loads.
  inline F4 Sample4(F4 x, F4 y) const {
    const F4 fx = (x - x0) * inv_cell, fy = (y - y0) * inv_cell;
    const I4 inside =
        (fx >= 0.0f) & (fy >= 0.0f) & (fx < static_cast<float>(nx - 1)) & (fy < static_cast<float>(ny - 1));
    const I4 ix = __builtin_convertvector(Select(inside, fx, Splat(0.0f)), I4);
    const I4 iy = __builtin_convertvector(Select(inside, fy, Splat(0.0f)), I4);
    const I4 bi = ix / kBlock, bj = iy / kBlock;
    bool any = false;
    for (int k = 0; k < 4; ++k) any |= inside[k] && shaded_block[static_cast<std::size_t>(bj[k]) * bx + bi[k]];
    if (!any) return Splat(1.0f);
    F4 out;
    for (int k = 0; k < 4; ++k) out[k] = Sample(x[k], y[k]);
    return out;
  }
#endif
  float Sample(float x, float y) const {
    float fx, fy;
    int ix, iy;
    if (!GridCell(x, y, x0, y0, inv_cell, nx, ny, &fx, &fy, &ix, &iy)) return 1.0f;
    if (!shaded_block[static_cast<std::size_t>(iy / kBlock) * bx + ix / kBlock]) return 1.0f;
    const float tx = fx - ix, ty = fy - iy;
    const std::uint8_t* r0 = &fine[static_cast<std::size_t>(iy) * nx + ix];
    const std::uint8_t* r1 = r0 + nx;
    const float a = r0[0] + (static_cast<float>(r0[1]) - r0[0]) * tx;
    const float b = r1[0] + (static_cast<float>(r1[1]) - r1[0]) * tx;
    return (a + (b - a) * ty) * (1.0f / 255.0f);
  }
};

// Rasterizes each rock's shadow footprint on the terrain at 5 mm into `ground_sun`, for the sun
// direction `sun` (unit, world frame, towards the sun).
void BuildGroundShadow(const std::vector<RockRender>& rocks, const HeightGrid& terrain, V3 sun, ShadowMask* ground_sun);

}  // namespace render
}  // namespace rover
