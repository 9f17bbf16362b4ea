#pragma once

// The terrain as the renderer sees it: a bilinear height field over the yard and its fade band,
// with the first-hit ray intersection. Internal to rover_sim_cameras.

#include <cmath>
#include <cstdint>
#include <vector>

#include "rover_server/sim/render_math.h"

namespace rover {

class SimWorld;

namespace render {

// What the ground is at one (x, y): height, gradient and low-frequency soil albedo.
struct GroundSample {
  float h = 0, gx = 0, gy = 0, albedo = 0;
};

// A ground hit of a neighbouring ray, to start the next one's search from.
struct GroundHint {
  V3 p;
  float gx, gy;
};

// The terrain as a bilinear height field, with the first-hit ray intersection the renderer needs.
// Each node also holds the soil's low-frequency albedo (patches and mottling), so shading the hit
// reuses the cache lines the intersection just read.
struct HeightGrid {
  float x0 = 0, y0 = 0, cell = 1, inv_cell = 1;
  int nx = 0, ny = 0;
  std::vector<float> nodes;  // interleaved: height, albedo
  float outside_albedo = 0;
  float z_min = 0, z_max = 0;
  float lipschitz = 0;  // bound on |grad h|, so marching never steps over the first hit

  void Init(double min_x, double min_y, double max_x, double max_y, double cell_m) {
    x0 = static_cast<float>(min_x);
    y0 = static_cast<float>(min_y);
    cell = static_cast<float>(cell_m);
    inv_cell = 1.0f / cell;
    nx = static_cast<int>(std::ceil((max_x - min_x) / cell_m)) + 1;
    ny = static_cast<int>(std::ceil((max_y - min_y) / cell_m)) + 1;
    nodes.assign(2 * static_cast<std::size_t>(nx) * ny, 0.0f);
  }
  double NodeX(int i) const { return static_cast<double>(x0) + static_cast<double>(cell) * i; }
  double NodeY(int j) const { return static_cast<double>(y0) + static_cast<double>(cell) * j; }
  float& HeightAt(int i, int j) { return nodes[2 * (static_cast<std::size_t>(j) * nx + i)]; }
  float& AlbedoAt(int i, int j) { return nodes[2 * (static_cast<std::size_t>(j) * nx + i) + 1]; }

  // Beyond the grid: the plane z = 0 (the grid's border is faded to it) and the base albedo.
  GroundSample Sample(float x, float y) const {
    GroundSample g;
    float fx, fy;
    int ix, iy;
    if (!GridCell(x, y, x0, y0, inv_cell, nx, ny, &fx, &fy, &ix, &iy)) {
      g.albedo = outside_albedo;
      return g;
    }
    const float tx = fx - ix, ty = fy - iy;
    const float* r0 = &nodes[2 * (static_cast<std::size_t>(iy) * nx + ix)];
    const float* r1 = r0 + 2 * nx;
    const float d0 = r0[2] - r0[0], d1 = r1[2] - r1[0];
    const float a = r0[0] + d0 * tx, b = r1[0] + d1 * tx;
    g.gx = (d0 + (d1 - d0) * ty) * inv_cell;
    g.gy = (b - a) * inv_cell;
    g.h = a + (b - a) * ty;
    const float aa = r0[1] + (r0[3] - r0[1]) * tx, ab = r1[1] + (r1[3] - r1[1]) * tx;
    g.albedo = aa + (ab - aa) * ty;
    return g;
  }

#if ROVER_RENDER_SSE
  // Sample for four points: the same bilinear interpolation, gathered lane by lane.
  inline void Sample4(F4 x, F4 y, F4* h, F4* gx_out, F4* gy_out, F4* albedo) const {
    const F4 fx = (x - x0) * inv_cell, fy = (y - y0) * inv_cell;
    const I4 inside =
        (fx >= 0.0f) & (fy >= 0.0f) & (fx < static_cast<float>(nx - 1)) & (fy < static_cast<float>(ny - 1));
    const F4 fxc = Select(inside, fx, Splat(0.0f)), fyc = Select(inside, fy, Splat(0.0f));
    const I4 ix = __builtin_convertvector(fxc, I4), iy = __builtin_convertvector(fyc, I4);
    const F4 tx = fxc - __builtin_convertvector(ix, F4), ty = fyc - __builtin_convertvector(iy, F4);
    F4 h00, h10, h01, h11, a00, a10, a01, a11;
    for (int k = 0; k < 4; ++k) {
      const float* r0 = &nodes[2 * (static_cast<std::size_t>(iy[k]) * nx + ix[k])];
      const float* r1 = r0 + 2 * nx;
      h00[k] = r0[0];
      a00[k] = r0[1];
      h10[k] = r0[2];
      a10[k] = r0[3];
      h01[k] = r1[0];
      a01[k] = r1[1];
      h11[k] = r1[2];
      a11[k] = r1[3];
    }
    const F4 d0 = h10 - h00, d1 = h11 - h01;
    const F4 a = h00 + d0 * tx, b = h01 + d1 * tx;
    const F4 zero = Splat(0.0f);
    *gx_out = Select(inside, (d0 + (d1 - d0) * ty) * inv_cell, zero);
    *gy_out = Select(inside, (b - a) * inv_cell, zero);
    *h = Select(inside, a + (b - a) * ty, zero);
    const F4 aa = a00 + (a10 - a00) * tx, ab = a01 + (a11 - a01) * tx;
    *albedo = Select(inside, aa + (ab - aa) * ty, Splat(outside_albedo));
  }
#endif

  // Ray parameter interval inside the grid's rectangle; false if the ray misses it.
  bool Slab(V3 o, V3 d, float* t_enter, float* t_exit) const;

  // First t > 0 where o + t d meets the ground. `hint` is a nearby ray's hit (a point on the
  // ground and the gradient there) or null: where the ray provably crosses the surface only once,
  // its intersection with the hint's tangent plane is the first guess, and usually within
  // tolerance at the first sample.
  enum FastResult { kMiss, kHit, kNeedsGeneral };
  // The common cases, inlined: rising above every hill (kMiss), or descending faster than any
  // slope of the surface (kHit: f(t) = o.z + t d.z - h(t) strictly decreases, so it has one root,
  // bracketed by the planes z_max and z_min, and Newton may start anywhere - at the hint's tangent
  // plane, usually within tolerance at the first sample). Anything else is kNeedsGeneral.
  inline __attribute__((always_inline)) int IntersectFast(V3 o, V3 d, const GroundHint* hint, float* t_hit,
                                                          GroundSample* at_hit) const {
    // 0.1 mm along z, a tenth of what the truth promises.
    constexpr float kFastTolM = 1e-4f;
    if (!(o.z > z_max)) return kNeedsGeneral;
    if (d.z >= 0.0f) return kMiss;
    if (!(d.z * d.z > lipschitz * lipschitz * (d.x * d.x + d.y * d.y))) return kNeedsGeneral;
    const float inv_descent = -1.0f / d.z;
    float lo = (o.z - z_max) * inv_descent, hi = (o.z - z_min) * inv_descent;
    float t = lo;
    if (hint) {
      const float slope = d.z - hint->gx * d.x - hint->gy * d.y;
      const float guess = (hint->p.z - o.z + hint->gx * (o.x - hint->p.x) + hint->gy * (o.y - hint->p.y)) / slope;
      if (guess > lo && guess < hi) t = guess;
    }
    GroundSample g;
    for (int k = 0; k < 30; ++k) {
      g = Sample(o.x + t * d.x, o.y + t * d.y);
      const float f = o.z + t * d.z - g.h;
      if (std::abs(f) <= kFastTolM || hi - lo <= 1e-6f * hi) break;
      if (f > 0.0f) {
        lo = t;
      } else {
        hi = t;
      }
      const float tn = t - f / (d.z - (g.gx * d.x + g.gy * d.y));
      t = tn > lo && tn < hi ? tn : 0.5f * (lo + hi);
    }
    *t_hit = t;
    *at_hit = g;
    return kHit;
  }

  // First t > 0 where o + t d meets the ground. `hint` is a nearby ray's hit (a point on the
  // ground and the gradient there) or null.
  bool Intersect(V3 o, V3 d, const GroundHint* hint, float* t_hit, GroundSample* at_hit) const {
    const int fast = IntersectFast(o, d, hint, t_hit, at_hit);
    if (fast != kNeedsGeneral) return fast == kHit;
    return IntersectGeneral(o, d, t_hit, at_hit);
  }

  // The general case (near the horizon, or steep relief): march with steps that cannot pass the
  // first root, then Newton and a bracketed regula falsi.
  __attribute__((noinline)) bool IntersectGeneral(V3 o, V3 d, float* t_hit, GroundSample* at_hit) const;
};

// The yard's relief on a grid fine enough that bilinear interpolation stays within 0.05 mm of
// SimWorld::GroundHeight, fading into the level lab floor beyond RenderScene::kExactTerrainMarginM.
void BuildTerrainGrid(const SimWorld& world, HeightGrid* terrain);

}  // namespace render
}  // namespace rover
