#include "rover_server/sim/render_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/world.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#define ROVER_RENDER_SSE 1
#else
#define ROVER_RENDER_SSE 0
#endif

namespace rover {
namespace {

// ---------------------------------------------------------------------------------------------
// Small float vector maths for the per-pixel loops (Eigen's expression templates buy nothing at
// this size and cost compile time).

struct V3 {
  float x, y, z;
};
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(V3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
inline float Dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 Normalized(V3 a) {
  const float n = std::sqrt(Dot(a, a));
  return n > 0.0f ? a * (1.0f / n) : V3{0.0f, 0.0f, 1.0f};
}
inline V3 ToV3(const Eigen::Vector3d& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

// Row-major 3x3.
struct M3 {
  float m[9];
  V3 operator*(V3 v) const {
    return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
            m[6] * v.x + m[7] * v.y + m[8] * v.z};
  }
  V3 TransposeTimes(V3 v) const {
    return {m[0] * v.x + m[3] * v.y + m[6] * v.z, m[1] * v.x + m[4] * v.y + m[7] * v.z,
            m[2] * v.x + m[5] * v.y + m[8] * v.z};
  }
};
M3 ToM3(const Eigen::Matrix3d& r) {
  M3 out;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.m[3 * i + j] = static_cast<float>(r(i, j));
  }
  return out;
}

inline int FastFloor(float x) {
  const int i = static_cast<int>(x);
  return i - (x < static_cast<float>(i));
}
inline float Clamp01(float x) { return x < 0.0f ? 0.0f : (x > 1.0f ? 1.0f : x); }
inline float Smoothstep(float edge0, float edge1, float x) {
  const float t = Clamp01((x - edge0) / (edge1 - edge0));
  return t * t * (3.0f - 2.0f * t);
}
// log2 to a few percent: only picks mip levels.
inline float FastLog2(float x) {
  std::uint32_t bits;
  std::memcpy(&bits, &x, sizeof(bits));
  const float exponent = static_cast<float>(static_cast<int>((bits >> 23) & 255u) - 127);
  bits = (bits & 0x007FFFFFu) | 0x3F800000u;
  float m;
  std::memcpy(&m, &bits, sizeof(m));
  return exponent + (-0.34484843f * m + 2.02466578f) * m - 0.67487759f;
}

#if ROVER_RENDER_SSE
// Four floats (or ints) in an SSE register, through GCC's vector extensions: the per-pixel hot path
// runs four pixels at a time where they are all plain ground or sky. SSE2 is the x86-64 baseline,
// so this needs no special compiler flags.
typedef float F4 __attribute__((vector_size(16)));
typedef int I4 __attribute__((vector_size(16)));
inline F4 Splat(float v) { return F4{v, v, v, v}; }
inline F4 Load4(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
inline F4 Sqrt4(F4 v) { return reinterpret_cast<F4>(_mm_sqrt_ps(reinterpret_cast<__m128>(v))); }
inline F4 Min4(F4 a, F4 b) {
  return reinterpret_cast<F4>(_mm_min_ps(reinterpret_cast<__m128>(a), reinterpret_cast<__m128>(b)));
}
inline F4 Max4(F4 a, F4 b) {
  return reinterpret_cast<F4>(_mm_max_ps(reinterpret_cast<__m128>(a), reinterpret_cast<__m128>(b)));
}
inline F4 Abs4(F4 v) { return reinterpret_cast<F4>(reinterpret_cast<I4>(v) & 0x7fffffff); }
inline F4 Clamp01x4(F4 v) { return Min4(Max4(v, Splat(0.0f)), Splat(1.0f)); }
inline F4 Select(I4 mask, F4 a, F4 b) { return mask ? a : b; }
inline bool Any(I4 mask) { return _mm_movemask_ps(reinterpret_cast<__m128>(mask)) != 0; }
inline bool All(I4 mask) { return _mm_movemask_ps(reinterpret_cast<__m128>(mask)) == 15; }
// FastLog2 for four values.
inline F4 FastLog2x4(F4 x) {
  const I4 bits = reinterpret_cast<I4>(x);
  const F4 exponent = __builtin_convertvector(((bits >> 23) & 255) - 127, F4);
  const F4 m = reinterpret_cast<F4>((bits & 0x007FFFFF) | 0x3F800000);
  return exponent + (-0.34484843f * m + 2.02466578f) * m - 0.67487759f;
}
#endif

std::uint64_t Mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
// A uniform [0, 1) value for an integer lattice point: the building block of value noise.
inline float LatticeValue(std::uint64_t seed, std::int64_t i, std::int64_t j, std::int64_t k = 0) {
  const std::uint64_t h =
      Mix64(seed ^ Mix64(static_cast<std::uint64_t>(i) * 0x8da6b343ull + static_cast<std::uint64_t>(j) * 0xd8163841ull +
                         static_cast<std::uint64_t>(k) * 0xcb1ab31full));
  return static_cast<float>(h >> 40) * (1.0f / 16777216.0f);
}
inline float Fade(float t) { return t * t * (3.0f - 2.0f * t); }

// 2D value noise in [0, 1]; with period > 0 the lattice wraps so the result tiles.
float ValueNoise2(std::uint64_t seed, double x, double y, std::int64_t period = 0) {
  const double fx = std::floor(x), fy = std::floor(y);
  std::int64_t i = static_cast<std::int64_t>(fx), j = static_cast<std::int64_t>(fy);
  const float tx = Fade(static_cast<float>(x - fx)), ty = Fade(static_cast<float>(y - fy));
  auto wrap = [period](std::int64_t v) { return period > 0 ? ((v % period) + period) % period : v; };
  const float v00 = LatticeValue(seed, wrap(i), wrap(j)), v10 = LatticeValue(seed, wrap(i + 1), wrap(j));
  const float v01 = LatticeValue(seed, wrap(i), wrap(j + 1)), v11 = LatticeValue(seed, wrap(i + 1), wrap(j + 1));
  const float a = v00 + (v10 - v00) * tx, b = v01 + (v11 - v01) * tx;
  return a + (b - a) * ty;
}

// ---------------------------------------------------------------------------------------------
// Grids over the ground.

// The cell of a grid holding (x, y), for bilinear lookups: false outside [0, n - 1) on either axis
// (NaN included), so the truncation that follows is a floor and always defined.
inline bool GridCell(float x, float y, float x0, float y0, float inv_cell, int nx, int ny, float* fx, float* fy,
                     int* ix, int* iy) {
  *fx = (x - x0) * inv_cell;
  *fy = (y - y0) * inv_cell;
  if (!(*fx >= 0.0f && *fy >= 0.0f && *fx < static_cast<float>(nx - 1) && *fy < static_cast<float>(ny - 1))) {
    return false;
  }
  *ix = static_cast<int>(*fx);
  *iy = static_cast<int>(*fy);
  return true;
}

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
  void Finish() {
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
  bool Slab(V3 o, V3 d, float* t_enter, float* t_exit) const {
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
  __attribute__((noinline)) bool IntersectGeneral(V3 o, V3 d, float* t_hit, GroundSample* at_hit) const {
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
};

// A periodic square texture with a mip chain, sampled trilinearly by footprint so that detail
// finer than a pixel averages out instead of aliasing. Texels are 8-bit over [0.5, 1.5): a
// multiplicative detail around 1, a quarter of the cache footprint of floats.
class MipTexture {
 public:
  void Build(const std::vector<float>& base, int size) {
    levels_.clear();
    std::vector<float> current = base;
    int n = size;
    while (true) {
      Level level{n, std::vector<std::uint8_t>(current.size())};
      for (std::size_t i = 0; i < current.size(); ++i) {
        level.texels[i] = static_cast<std::uint8_t>(std::clamp(std::lround((current[i] - 0.5f) * 255.0f), 0L, 255L));
      }
      levels_.push_back(std::move(level));
      if (n == 1) {
        mean_ = current[0];
        break;
      }
      const int m = n / 2;
      std::vector<float> coarse(static_cast<std::size_t>(m) * m);
      for (int j = 0; j < m; ++j) {
        for (int i = 0; i < m; ++i) {
          const float* a = &current[static_cast<std::size_t>(2 * j) * n + 2 * i];
          const float* b = a + n;
          coarse[static_cast<std::size_t>(j) * m + i] = 0.25f * (a[0] + a[1] + b[0] + b[1]);
        }
      }
      current = std::move(coarse);
      n = m;
    }
  }
  float mean() const { return mean_; }

#if ROVER_RENDER_SSE
  // Sample for four points, with the same level choice and weights.
  inline F4 Sample4(F4 u, F4 v, F4 footprint_texels) const {
    const F4 lod = Select(footprint_texels <= 1.0f, Splat(0.0f), FastLog2x4(Max4(footprint_texels, Splat(1.0f))));
    const I4 l0 = __builtin_convertvector(lod, I4);
    const F4 w = Clamp01x4(2.0f * (lod - __builtin_convertvector(l0, F4)) - 0.5f);
    const int last = static_cast<int>(levels_.size()) - 1;
    // Usually all four lanes want the same levels: then the lookups are four-wide too.
    if (l0[0] == l0[1] && l0[0] == l0[2] && l0[0] == l0[3] && l0[0] < last && All(footprint_texels < 2048.0f)) {
      const I4 w_zero = w <= 0.0f, w_one = w >= 1.0f;
      const F4 a = All(w_one) ? Splat(0.0f) : Bilinear4(l0[0], u, v);
      const F4 b = All(w_zero) ? Splat(0.0f) : Bilinear4(l0[0] + 1, u, v);
      return Select(w_zero, a, Select(w_one, b, a + (b - a) * w));
    }
    F4 out;
    for (int k = 0; k < 4; ++k) {
      // Far away the footprint covers the whole tile: its mean, without texel coordinates that overflow.
      if (l0[k] >= last || !(footprint_texels[k] < 2048.0f)) {
        out[k] = mean_;
        continue;
      }
      const float a = w[k] < 1.0f ? Bilinear(l0[k], u[k], v[k]) : 0.0f;
      const float b = w[k] > 0.0f ? Bilinear(l0[k] + 1, u[k], v[k]) : 0.0f;
      out[k] = w[k] <= 0.0f ? a : (w[k] >= 1.0f ? b : a + (b - a) * w[k]);
    }
    return out;
  }
#endif

  // (u, v) in level-0 texels; footprint in level-0 texels.
  float Sample(float u, float v, float footprint_texels) const {
    if (footprint_texels <= 1.0f) return Bilinear(0, u, v);
    const float lod = FastLog2(footprint_texels);
    const int l0 = static_cast<int>(lod);
    if (l0 >= static_cast<int>(levels_.size()) - 1) return mean_;
    // "Brilinear": blend the two levels only across the middle half of each octave and take the
    // nearer level elsewhere. Half the lookups of trilinear, and no visible seam at this contrast.
    const float frac = lod - l0;
    if (frac < 0.25f) return Bilinear(l0, u, v);
    if (frac > 0.75f) return Bilinear(l0 + 1, u, v);
    const float a = Bilinear(l0, u, v);
    const float b = Bilinear(l0 + 1, u, v);
    return a + (b - a) * (2.0f * frac - 0.5f);
  }

 private:
  struct Level {
    int size;
    std::vector<std::uint8_t> texels;
  };

#if ROVER_RENDER_SSE
  // Bilinear for four points at one level, in the same fixed point.
  F4 Bilinear4(int level, F4 u, F4 v) const {
    const Level& l = levels_[level];
    const float scale = kFixedScale[level];
    const I4 fu = __builtin_convertvector(u * scale + (16777216.0f - 128.0f), I4);
    const I4 fv = __builtin_convertvector(v * scale + (16777216.0f - 128.0f), I4);
    const int mask = l.size - 1;
    const I4 u0 = (fu >> 8) & mask, u1 = (u0 + 1) & mask;
    const I4 v0 = (fv >> 8) & mask, v1 = (v0 + 1) & mask;
    const I4 tu = fu & 255, tv = fv & 255;
    I4 t00, t10, t01, t11;
    for (int k = 0; k < 4; ++k) {
      const std::uint8_t* r0 = &l.texels[static_cast<std::size_t>(v0[k]) * l.size];
      const std::uint8_t* r1 = &l.texels[static_cast<std::size_t>(v1[k]) * l.size];
      t00[k] = r0[u0[k]];
      t10[k] = r0[u1[k]];
      t01[k] = r1[u0[k]];
      t11[k] = r1[u1[k]];
    }
    const I4 a = (t00 << 8) + (t10 - t00) * tu;
    const I4 b = (t01 << 8) + (t11 - t01) * tu;
    const I4 value = (a << 8) + (b - a) * tv;
    return 0.5f + __builtin_convertvector(value, F4) * (1.0f / (255.0f * 65536.0f));
  }
#endif

  // Fixed point with 8 fractional bits. The 2^24 offset (65536 texels, a multiple of every level's
  // size) keeps coordinates positive so truncation is floor; it limits |u|, |v| to 65536 texels
  // (131 m), beyond which footprints are far too large to get here.
  float Bilinear(int level, float u, float v) const {
    const Level& l = levels_[level];
    const float scale = kFixedScale[level];
    const int fu = static_cast<int>(u * scale + (16777216.0f - 128.0f));
    const int fv = static_cast<int>(v * scale + (16777216.0f - 128.0f));
    const int mask = l.size - 1;
    const int u0 = (fu >> 8) & mask, u1 = (u0 + 1) & mask;
    const int v0 = (fv >> 8) & mask, v1 = (v0 + 1) & mask;
    const int tu = fu & 255, tv = fv & 255;
    const std::uint8_t* r0 = &l.texels[static_cast<std::size_t>(v0) * l.size];
    const std::uint8_t* r1 = &l.texels[static_cast<std::size_t>(v1) * l.size];
    const int a = (r0[u0] << 8) + (r0[u1] - r0[u0]) * tu;
    const int b = (r1[u0] << 8) + (r1[u1] - r1[u0]) * tu;
    const int value = (a << 8) + (b - a) * tv;  // texel value x 2^16
    return 0.5f + static_cast<float>(value) * (1.0f / (255.0f * 65536.0f));
  }
  // 256 / 2^level: level-0 texel coordinates to 8-bit fixed point at each level.
  static constexpr float kFixedScale[16] = {256.0f, 128.0f, 64.0f, 32.0f,  16.0f,   8.0f,     4.0f,      2.0f,
                                            1.0f,   0.5f,   0.25f, 0.125f, 0.0625f, 0.03125f, 0.015625f, 0.0078125f};
  std::vector<Level> levels_;
  float mean_ = 1.0f;
};

// A periodic lattice of random values for the rocks' solid (3D) texture.
class NoiseVolume {
 public:
  static constexpr int kSize = 32;
  explicit NoiseVolume(std::uint64_t seed) : values_(kSize * kSize * kSize) {
    for (int k = 0; k < kSize; ++k) {
      for (int j = 0; j < kSize; ++j) {
        for (int i = 0; i < kSize; ++i) values_[(k * kSize + j) * kSize + i] = LatticeValue(seed, i, j, k);
      }
    }
  }
  // Value noise in [0, 1], features about one unit across.
  float Sample(V3 p) const {
    const int ix = FastFloor(p.x), iy = FastFloor(p.y), iz = FastFloor(p.z);
    const float tx = Fade(p.x - ix), ty = Fade(p.y - iy), tz = Fade(p.z - iz);
    constexpr int m = kSize - 1;
    const int x0 = ix & m, x1 = (ix + 1) & m, y0 = iy & m, y1 = (iy + 1) & m, z0 = iz & m, z1 = (iz + 1) & m;
    auto at = [&](int x, int y, int z) { return values_[(z * kSize + y) * kSize + x]; };
    const float c00 = at(x0, y0, z0) + (at(x1, y0, z0) - at(x0, y0, z0)) * tx;
    const float c10 = at(x0, y1, z0) + (at(x1, y1, z0) - at(x0, y1, z0)) * tx;
    const float c01 = at(x0, y0, z1) + (at(x1, y0, z1) - at(x0, y0, z1)) * tx;
    const float c11 = at(x0, y1, z1) + (at(x1, y1, z1) - at(x0, y1, z1)) * tx;
    const float c0 = c00 + (c10 - c00) * ty, c1 = c01 + (c11 - c01) * ty;
    return c0 + (c1 - c0) * tz;
  }

 private:
  std::vector<float> values_;
};

// ---------------------------------------------------------------------------------------------
// Rocks.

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

}  // namespace

// ---------------------------------------------------------------------------------------------

struct RenderScene::Impl {
  HeightGrid terrain;
  ShadowMask ground_sun;   // fraction of sun past the rocks, world-static
  MipTexture soil_detail;  // fine grain, mean 1, tiled
  float soil_texel_m = 0.002f;
  float inv_soil_texel_m = 500.0f;
  NoiseVolume rock_noise{0x5eed0fa11ull};
  std::vector<RockRender> rocks;
  V3 sun{0, 0, 1};
  float yard_x = 0, yard_y = 0;

  void BuildTerrain(const SimWorld& world);
  void BuildSoil(const SimWorld& world);
  void BuildRocks(const SimWorld& world);

  class Frame;

  float ShadeGround(V3 p, const GroundSample& ground, float footprint_m, V3 view_dir, const Lighting& lighting,
                    const SceneOverlay* overlay) const;
  // ShadeGround without an overlay, inlined into the common per-pixel path.
  inline __attribute__((always_inline)) float ShadeGroundInline(V3 p, const GroundSample& ground, float footprint_m,
                                                                V3 view_dir, const Lighting& lighting) const;
  float ShadeRock(const RockRender& rock, V3 p, float footprint_m, V3 view_dir, const Lighting& lighting) const;
};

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

void RenderScene::Impl::BuildTerrain(const SimWorld& world) {
  const double margin = kExactTerrainMarginM + kTerrainFadeM;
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

void RenderScene::Impl::BuildSoil(const SimWorld& world) {
  const std::uint64_t seed = Mix64(world.spec().random().seed() ^ 0x50117ull);
  const float base = static_cast<float>(world.soil_albedo());
  // Low frequency: softer simulant a little brighter, and mottling at 0.15-1.5 m. The lab floor
  // around the yard is lighter and even; the soil meets it over a couple of centimetres.
  const float floor = static_cast<float>(kLabFloorAlbedo);
  terrain.outside_albedo = floor;
  for (int j = 0; j < terrain.ny; ++j) {
    for (int i = 0; i < terrain.nx; ++i) {
      const double x = terrain.NodeX(i), y = terrain.NodeY(j);
      const double outside_m =
          std::hypot(std::max({-x, x - world.size_x_m(), 0.0}), std::max({-y, y - world.size_y_m(), 0.0})) -
          std::max(0.0, std::min({x, y, world.size_x_m() - x, world.size_y_m() - y}));
      const double soil_share = std::clamp(0.5 - outside_m / 0.03, 0.0, 1.0);
      double factor = 1.0 + 0.14 * (world.Softness(x, y) - 0.5);
      factor *= 1.0 + 0.12 * (ValueNoise2(seed, x / 1.5, y / 1.5) - 0.5) +
                0.10 * (ValueNoise2(seed + 1, x / 0.5, y / 0.5) - 0.5) +
                0.08 * (ValueNoise2(seed + 2, x / 0.17, y / 0.17) - 0.5);
      terrain.AlbedoAt(i, j) = static_cast<float>(floor + (base * factor - floor) * soil_share);
    }
  }
  // Fine grain: a tiled 2 mm texture of value-noise octaves (4-64 mm) and scattered grains, low
  // contrast (about 5% rms) so the wavelet texture operator stays mostly quiet on soil.
  constexpr int kSize = 1024;
  std::vector<float> detail(static_cast<std::size_t>(kSize) * kSize, 0.0f);
  const std::array<std::pair<int, float>, 5> octaves = {{{2, 0.7f}, {4, 1.0f}, {8, 0.9f}, {16, 0.7f}, {32, 0.5f}}};
  for (const auto& [wavelength, amplitude] : octaves) {
    const std::int64_t period = kSize / wavelength;
    const std::uint64_t octave_seed = Mix64(seed + static_cast<std::uint64_t>(wavelength));
    for (int j = 0; j < kSize; ++j) {
      for (int i = 0; i < kSize; ++i) {
        detail[static_cast<std::size_t>(j) * kSize + i] +=
            amplitude * (ValueNoise2(octave_seed, static_cast<double>(i) / wavelength,
                                     static_cast<double>(j) / wavelength, period) -
                         0.5f);
      }
    }
  }
  double sum = 0.0, sum2 = 0.0;
  for (float v : detail) {
    sum += v;
    sum2 += static_cast<double>(v) * v;
  }
  const double mean = sum / detail.size();
  const double rms = std::sqrt(std::max(1e-12, sum2 / detail.size() - mean * mean));
  constexpr double kContrast = 0.045;
  for (float& v : detail) v = static_cast<float>(1.0 + kContrast * (v - mean) / rms);
  // Grains: small bright and dark specks 2-6 mm across.
  std::mt19937_64 rng(seed + 99);
  std::uniform_real_distribution<double> pos(0.0, kSize), radius(0.7, 1.6), tone(-0.10, 0.10);
  for (int g = 0; g < 14000; ++g) {
    const double cx = pos(rng), cy = pos(rng), r = radius(rng), a = tone(rng);
    for (int dj = -2; dj <= 2; ++dj) {
      for (int di = -2; di <= 2; ++di) {
        const int i = static_cast<int>(std::floor(cx)) + di, j = static_cast<int>(std::floor(cy)) + dj;
        const double dist = std::hypot(i + 0.5 - cx, j + 0.5 - cy);
        const double cover = std::clamp(r + 0.5 - dist, 0.0, 1.0);
        if (cover <= 0.0) continue;
        detail[static_cast<std::size_t>(j & (kSize - 1)) * kSize + (i & (kSize - 1))] += static_cast<float>(a * cover);
      }
    }
  }
  soil_detail.Build(detail, kSize);
}

void RenderScene::Impl::BuildRocks(const SimWorld& world) {
  rocks.clear();
  for (const RockModel& m : world.rocks()) {
    RockRender r;
    r.id = m.id;
    r.center = ToV3(m.center_m);
    r.cos_yaw = static_cast<float>(std::cos(m.yaw_rad));
    r.sin_yaw = static_cast<float>(std::sin(m.yaw_rad));
    r.inv_radii = {static_cast<float>(1.0 / m.radii_m.x()), static_cast<float>(1.0 / m.radii_m.y()),
                   static_cast<float>(1.0 / m.radii_m.z())};
    r.min_radius = static_cast<float>(m.radii_m.minCoeff());
    r.bound_radius = static_cast<float>(m.radii_m.maxCoeff()) * 1.0001f;
    r.albedo = static_cast<float>(m.albedo);
    r.inv_texture_scale = static_cast<float>(1.0 / std::max(1e-3, m.texture_scale_m));
    const std::uint64_t h = Mix64(m.texture_seed);
    r.texture_offset = {static_cast<float>(h & 0xffff) / 65536.0f * NoiseVolume::kSize,
                        static_cast<float>((h >> 16) & 0xffff) / 65536.0f * NoiseVolume::kSize,
                        static_cast<float>((h >> 32) & 0xffff) / 65536.0f * NoiseVolume::kSize};
    rocks.push_back(r);
  }
  // Which rocks can shadow which: the sun ray from rock i's bounding sphere passes rock j's.
  for (std::size_t i = 0; i < rocks.size(); ++i) {
    for (std::size_t j = 0; j < rocks.size(); ++j) {
      if (i == j) continue;
      const V3 v = rocks[j].center - rocks[i].center;
      const float along = Dot(v, sun);
      const float reach = rocks[i].bound_radius + rocks[j].bound_radius;
      if (along < -reach) continue;
      const V3 perp = v - sun * along;
      if (Dot(perp, perp) < reach * reach) rocks[i].occluders.push_back(static_cast<int>(j));
    }
  }
  // The ground's shadow mask: each rock's shadow footprint, rasterized at 5 mm.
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

inline float RenderScene::Impl::ShadeGroundInline(V3 p, const GroundSample& ground, float footprint_m, V3 view_dir,
                                                  const Lighting& lighting) const {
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

float RenderScene::Impl::ShadeGround(V3 p, const GroundSample& ground, float footprint_m, V3 view_dir,
                                     const Lighting& lighting, const SceneOverlay* overlay) const {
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

float RenderScene::Impl::ShadeRock(const RockRender& rock, V3 p, float footprint_m, V3 view_dir,
                                   const Lighting& lighting) const {
  V3 n = rock.NormalAt(p);
  const float cos_view = std::max(0.05f, std::abs(Dot(n, view_dir)));
  // Footprint in texture units: features of about one unit are the rock's grain.
  const float f = footprint_m / cos_view * rock.inv_texture_scale;
  const V3 local = rock.ToLocal(p) * rock.inv_texture_scale + rock.texture_offset;
  // Coarse facets with sharp boundaries (the "edgy" texture the wavelet operator fires on),
  // sharpening only as far as the footprint resolves, and fading to the mean beyond it. The same
  // field bumps the normal, so facet boundaries shade as creases rather than paint.
  const float facets_weight = Smoothstep(2.0f, 0.5f, f);
  float tex = 1.0f;
  if (facets_weight > 0.0f) {
    const float n1 = rock_noise.Sample(local);
    const float sharpness = std::min(5.0f, 1.0f + 1.5f / std::max(f, 1e-3f));
    const float ramp = (n1 - 0.5f) * sharpness + 0.5f;
    const float facet = Clamp01(ramp);
    tex *= 1.0f + 0.36f * facets_weight * (2.0f * facet - 1.0f);
    constexpr float kStep = 0.08f;
    const float gx = (rock_noise.Sample({local.x + kStep, local.y, local.z}) - n1) * (1.0f / kStep);
    const float gy = (rock_noise.Sample({local.x, local.y + kStep, local.z}) - n1) * (1.0f / kStep);
    const float gz = (rock_noise.Sample({local.x, local.y, local.z + kStep}) - n1) * (1.0f / kStep);
    // Slope of the bump height per metre: relief of about a third of the grain size.
    const float k = 0.3f * facets_weight * (0.4f + 0.6f * (ramp > 0.0f && ramp < 1.0f ? sharpness : 0.0f));
    const V3 g{k * (rock.cos_yaw * gx - rock.sin_yaw * gy), k * (rock.sin_yaw * gx + rock.cos_yaw * gy), k * gz};
    n = Normalized(n - (g - n * Dot(g, n)));
    const float fine_weight = Smoothstep(0.8f, 0.2f, f);
    if (fine_weight > 0.0f) {
      const float n2 = rock_noise.Sample({local.y * 2.7f + 11.3f, local.z * 2.7f + 5.1f, local.x * 2.7f + 3.7f});
      // Cracks: thin dark lines along a level set of the finer noise.
      const float crack = 1.0f - Smoothstep(0.0f, 0.03f, std::abs(n2 - 0.5f));
      tex *= 1.0f - 0.3f * fine_weight * crack;
      // Speckle: mineral grains a fifth of the grain size, light and dark.
      const float speckle_weight = Smoothstep(0.25f, 0.08f, f);
      if (speckle_weight > 0.0f) {
        const float n3 = rock_noise.Sample({local.z * 5.3f + 2.9f, local.y * 5.3f + 7.7f, local.x * 5.3f + 13.1f});
        tex *= 1.0f + 0.2f * speckle_weight * (Clamp01((n3 - 0.5f) * 4.0f + 0.5f) - 0.5f);
      }
    }
  }
  const float tone = rock_noise.Sample({local.z * 0.35f + 17.0f, local.x * 0.35f + 9.0f, local.y * 0.35f + 1.0f});
  tex *= 0.85f + 0.3f * tone;
  float sun_fraction = 1.0f;
  const float ndl = Dot(n, sun);
  if (ndl > 0.0f) {
    for (int j : rock.occluders) {
      sun_fraction *= RockSunFraction(rocks[j], p, sun, 0.5f * footprint_m);
      if (sun_fraction <= 0.0f) break;
    }
  }
  return rock.albedo * tex * (lighting.ambient + std::max(0.0f, ndl) * sun_fraction);
}

RenderScene::RenderScene(const SimWorld& world) : impl_(std::make_unique<Impl>()) {
  sun_world_ = world.SunDirection();
  impl_->sun = ToV3(sun_world_);
  impl_->yard_x = static_cast<float>(world.size_x_m());
  impl_->yard_y = static_cast<float>(world.size_y_m());
  impl_->BuildTerrain(world);
  impl_->BuildSoil(world);
  impl_->BuildRocks(world);
}

RenderScene::~RenderScene() = default;

void RenderScene::RebuildRocks(const SimWorld& world) { impl_->BuildRocks(world); }

std::optional<double> RenderScene::IntersectGround(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) const {
  float t;
  GroundSample g;
  if (!impl_->terrain.Intersect(ToV3(origin), ToV3(dir), nullptr, &t, &g)) return std::nullopt;
  return static_cast<double>(t);
}

double RenderScene::RenderedGroundHeight(double x_m, double y_m) const {
  return impl_->terrain.Sample(static_cast<float>(x_m), static_cast<float>(y_m)).h;
}

double RenderScene::GroundSunFraction(double x_m, double y_m) const {
  return impl_->ground_sun.Sample(static_cast<float>(x_m), static_cast<float>(y_m));
}

namespace {

// A box in the rover frame, for the sky camera's view of the rover.
struct RoverPart {
  float lo[3], hi[3];
  float albedo;
  bool has_cross;
};

std::array<RoverPart, 7> RoverParts() {
  std::array<RoverPart, 7> parts{};
  parts[0] = {{-0.5f * static_cast<float>(lsr::kBodyLengthM), -0.5f * static_cast<float>(lsr::kBodyWidthM),
               static_cast<float>(lsr::kBodyBottomZM)},
              {0.5f * static_cast<float>(lsr::kBodyLengthM), 0.5f * static_cast<float>(lsr::kBodyWidthM),
               static_cast<float>(lsr::kBodyTopZM)},
              0.12f,
              true};
  int k = 1;
  for (double x : lsr::kWheelXM) {
    for (double side : {0.5, -0.5}) {
      const float cy = static_cast<float>(side * lsr::kTrackWidthM);
      const float r = static_cast<float>(lsr::kWheelRadiusM), w = static_cast<float>(0.5 * lsr::kWheelWidthM);
      parts[k++] = {
          {static_cast<float>(x) - r, cy - w, 0.0f}, {static_cast<float>(x) + r, cy + w, 2.0f * r}, 0.07f, false};
    }
  }
  return parts;
}

// Slab test; on a hit returns the entry distance and the entry face's outward normal (box frame).
bool IntersectBox(const RoverPart& b, V3 o, V3 d, float* t_hit, V3* normal) {
  float lo = 0.0f, hi = std::numeric_limits<float>::infinity();
  int axis = -1;
  float sign = 0.0f;
  const float origin[3] = {o.x, o.y, o.z}, dir[3] = {d.x, d.y, d.z};
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12f) {
      if (origin[a] < b.lo[a] || origin[a] > b.hi[a]) return false;
      continue;
    }
    float ta = (b.lo[a] - origin[a]) / dir[a], tb = (b.hi[a] - origin[a]) / dir[a];
    float face = -1.0f;
    if (ta > tb) {
      std::swap(ta, tb);
      face = 1.0f;
    }
    if (ta > lo) {
      lo = ta;
      axis = a;
      sign = face;
    }
    hi = std::min(hi, tb);
    if (lo > hi) return false;
  }
  if (axis < 0) return false;  // origin inside the box
  *t_hit = lo;
  *normal = {axis == 0 ? sign : 0.0f, axis == 1 ? sign : 0.0f, axis == 2 ? sign : 0.0f};
  return true;
}

}  // namespace

namespace {

// Per frame: each rock's ray transform (camera ray -> its unit-sphere frame) and the tiles its
// bounding cone can cover, as compressed per-tile lists.
struct FrameRock {
  V3 dir_cam;       // towards the centre, camera frame
  float cos_reach;  // of the bounding sphere's angular radius plus the anti-aliasing margin
  M3 a;
  V3 o_unit;
  float bound_m;
  int index;
};

}  // namespace

// One frame's tracing: the per-frame culling, and the per-pixel work in two forms. The common
// pixel (open ground or sky, no rock near its ray, no overlay) takes a short inlined path; every
// other pixel takes the general one. Splitting them keeps the common loop small enough for the
// compiler to hold it in registers.
class RenderScene::Impl::Frame {
 public:
  Frame(const Impl& scene, const RayGrid& grid, const Eigen::Isometry3d& T_world_cam, const Lighting& lighting,
        const SceneOverlay* overlay);

  void Run(const TraceOutput& out) const;

 private:
  // Shading of the far plain's level ground where the horizon blends into the sky.
  float SkyRadiance(V3 d) const { return lighting_.sky_radiance * (1.15f - 0.35f * std::max(0.0f, d.z)); }
  float FarGroundRadiance() const {
    return s_.terrain.outside_albedo * s_.soil_detail.mean() * (lighting_.ambient + std::max(0.0f, s_.sun.z));
  }
  // The share of the pixel above the horizon, from the ray's elevation and the pixel's size.
  static float SkyShare(V3 d, float spacing) { return Clamp01(0.5f + d.z / spacing); }

  inline void ScalarPixel(int x, int y, int tile_row, GroundHint* hint, bool* have_hint, const TraceOutput& out) const;
#if ROVER_RENDER_SSE
  // Four pixels of a row at once, if all four are open ground or sky; false (nothing written)
  // when any needs the scalar path.
  bool VectorGroup(int x, int y, int tile_row, GroundHint* hint, bool* have_hint, const TraceOutput& out) const;
#endif
  __attribute__((noinline)) void GeneralPixel(int i, int tile, V3 ray_cam, V3 d, GroundHint* hint, bool* have_hint,
                                              float* radiance, float* t_out, std::int32_t* id_out) const;

  const Impl& s_;
  const RayGrid& grid_;
  const Lighting& lighting_;
  const SceneOverlay* overlay_;
  M3 r_wc_;
  V3 o_;
  std::vector<FrameRock> frame_rocks_;
  std::vector<int> tile_begin_;
  std::vector<int> tile_items_;
  bool show_rover_ = false;
  std::array<RoverPart, 7> rover_parts_;
  M3 r_rover_world_{};
  V3 rover_origin_{};
};

RenderScene::Impl::Frame::Frame(const Impl& scene, const RayGrid& grid, const Eigen::Isometry3d& T_world_cam,
                                const Lighting& lighting, const SceneOverlay* overlay)
    : s_(scene), grid_(grid), lighting_(lighting), overlay_(overlay), rover_parts_(RoverParts()) {
  r_wc_ = ToM3(T_world_cam.linear());
  o_ = ToV3(T_world_cam.translation());
  const int tiles = grid.tiles_x() * grid.tiles_y();
  // Rays passing within half a pixel of a silhouette are blended with it: widen every cone by that.
  const float margin = grid.max_spacing_rad();
  std::vector<int> tile_count(tiles + 1, 0);
  std::vector<std::uint8_t> covers;
  frame_rocks_.reserve(s_.rocks.size());
  for (std::size_t k = 0; k < s_.rocks.size(); ++k) {
    const RockRender& rock = s_.rocks[k];
    const V3 v = rock.center - o_;
    const float dist = std::sqrt(Dot(v, v));
    const bool inside = dist <= rock.bound_radius;
    const V3 dir_cam = r_wc_.TransposeTimes(v * (1.0f / std::max(dist, 1e-6f)));
    const float alpha = inside ? 4.0f : std::asin(rock.bound_radius / dist) + margin;
    // Tile and rock cones overlap when the angle between their axes is below the sum of their
    // half angles: cos(angle) >= cos(h + a) = cos h cos a - sin h sin a.
    const float cos_alpha = std::cos(std::min(alpha, 3.14159f)), sin_alpha = std::sin(std::min(alpha, 3.14159f));
    const std::size_t base = covers.size();
    covers.resize(base + tiles, 0);
    bool any = false;
    for (int t = 0; t < tiles; ++t) {
      const RayGrid::TileCone& cone = grid.tile(t % grid.tiles_x(), t / grid.tiles_x());
      const bool past_half_turn = cone.half_angle_rad + alpha >= 3.14159f;
      const float cos_reach = cone.cos_half * cos_alpha - cone.sin_half * sin_alpha;
      const bool hit = past_half_turn || Dot(V3{cone.axis[0], cone.axis[1], cone.axis[2]}, dir_cam) >= cos_reach;
      covers[base + t] = hit;
      any |= hit;
    }
    if (!any) {
      covers.resize(base);
      continue;
    }
    FrameRock fr;
    // a = S^-1 Rz(-yaw) R_wc: camera-frame ray -> rock unit-sphere direction.
    for (int c = 0; c < 3; ++c) {
      const V3 col = rock.DirToUnit({r_wc_.m[c], r_wc_.m[3 + c], r_wc_.m[6 + c]});
      fr.a.m[c] = col.x;
      fr.a.m[3 + c] = col.y;
      fr.a.m[6 + c] = col.z;
    }
    fr.o_unit = rock.ToUnit(o_);
    fr.dir_cam = dir_cam;
    fr.cos_reach = alpha >= 3.14159f ? -2.0f : cos_alpha;
    fr.bound_m = rock.bound_radius;
    fr.index = static_cast<int>(k);
    frame_rocks_.push_back(fr);
    for (int t = 0; t < tiles; ++t) tile_count[t] += covers[base + t];
  }
  tile_begin_.assign(tiles + 1, 0);
  for (int t = 0; t < tiles; ++t) tile_begin_[t + 1] = tile_begin_[t] + tile_count[t];
  tile_items_.resize(tile_begin_[tiles]);
  std::vector<int> fill(tile_begin_.begin(), tile_begin_.end() - 1);
  for (std::size_t f = 0; f < frame_rocks_.size(); ++f) {
    const std::uint8_t* c = &covers[f * tiles];
    for (int t = 0; t < tiles; ++t) {
      if (c[t]) tile_items_[fill[t]++] = static_cast<int>(f);
    }
  }
  show_rover_ = overlay && overlay->show_rover;
  if (show_rover_) {
    r_rover_world_ = ToM3(overlay->T_world_rover.linear().transpose());
    rover_origin_ = ToV3(overlay->T_world_rover.translation());
  }
}

void RenderScene::Impl::Frame::Run(const TraceOutput& out) const {
  const int width = grid_.width();
  for (int y = 0; y < grid_.height(); ++y) {
    const int tile_row = (y / RayGrid::kTilePx) * grid_.tiles_x();
    GroundHint hint{};
    bool have_hint = false;
    int x = 0;
#if ROVER_RENDER_SSE
    // Four pixels at a time where all four are open ground or sky; the scalar path otherwise.
    if (!overlay_) {
      for (; x + 3 < width; x += 4) {
        if (VectorGroup(x, y, tile_row, &hint, &have_hint, out)) continue;
        for (int k = 0; k < 4; ++k) ScalarPixel(x + k, y, tile_row, &hint, &have_hint, out);
      }
    }
#endif
    for (; x < width; ++x) ScalarPixel(x, y, tile_row, &hint, &have_hint, out);
  }
}

inline void RenderScene::Impl::Frame::ScalarPixel(int x, int y, int tile_row, GroundHint* hint, bool* have_hint,
                                                  const TraceOutput& out) const {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int i = y * grid_.width() + x;
  const float* rc = grid_.ray(i);
  const V3 ray_cam{rc[0], rc[1], rc[2]};
  const V3 d = r_wc_ * ray_cam;
  const int tile = tile_row + x / RayGrid::kTilePx;
  float radiance, t = std::numeric_limits<float>::infinity();
  std::int32_t id = kSkyId;
  bool done = false;
  if (!overlay_) {
    bool rock_near = false;
    for (int it = tile_begin_[tile]; it < tile_begin_[tile + 1] && !rock_near; ++it) {
      const FrameRock& fr = frame_rocks_[tile_items_[it]];
      rock_near = Dot(fr.dir_cam, ray_cam) >= fr.cos_reach;
    }
    if (!rock_near) {
      const float spacing = grid_.spacing_rad(i);
      GroundSample g;
      const int hit = s_.terrain.IntersectFast(o_, d, *have_hint ? hint : nullptr, &t, &g);
      if (hit == HeightGrid::kMiss) {
        // Above the hills: sky, blended with the far plain within half a pixel of the horizon.
        const float sky = SkyRadiance(d);
        radiance = sky + (FarGroundRadiance() - sky) * (1.0f - SkyShare(d, spacing));
        t = std::numeric_limits<float>::infinity();
        done = true;
      } else if (hit == HeightGrid::kHit) {
        const V3 p = o_ + d * t;
        *hint = {p, g.gx, g.gy};
        *have_hint = true;
        radiance = s_.ShadeGroundInline(p, g, t * spacing, d, lighting_);
        const float sky_share = SkyShare(d, spacing);
        if (sky_share > 0.0f) radiance += (SkyRadiance(d) - radiance) * sky_share;
        id = kSoilId;
        done = true;
      }
    }
  }
  if (!done) GeneralPixel(i, tile, ray_cam, d, hint, have_hint, &radiance, &t, &id);
  if (out.radiance) out.radiance[i] = radiance;
  if (out.id) out.id[i] = id;
  const bool sky = id == kSkyId;
  if (out.range_m) out.range_m[i] = sky ? nan : t;
  if (out.points_cam_m) {
    float* pt = out.points_cam_m + 3 * static_cast<std::size_t>(i);
    if (sky) {
      pt[0] = pt[1] = pt[2] = nan;
    } else {
      pt[0] = ray_cam.x * t;
      pt[1] = ray_cam.y * t;
      pt[2] = ray_cam.z * t;
    }
  }
}

#if ROVER_RENDER_SSE
bool RenderScene::Impl::Frame::VectorGroup(int x, int y, int tile_row, GroundHint* hint, bool* have_hint,
                                           const TraceOutput& out) const {
  const int i0 = y * grid_.width() + x;
  const HeightGrid& terrain = s_.terrain;
  if (!(o_.z > terrain.z_max)) return false;
  const F4 rx = Load4(grid_.rays_x() + i0), ry = Load4(grid_.rays_y() + i0), rz = Load4(grid_.rays_z() + i0);
  // A rock's cone reaching any of the four rays: the scalar path handles the group.
  const int tile = tile_row + x / RayGrid::kTilePx;
  for (int it = tile_begin_[tile]; it < tile_begin_[tile + 1]; ++it) {
    const FrameRock& fr = frame_rocks_[tile_items_[it]];
    if (Any(fr.dir_cam.x * rx + fr.dir_cam.y * ry + fr.dir_cam.z * rz >= fr.cos_reach)) return false;
  }
  const M3& r = r_wc_;
  const F4 dx = r.m[0] * rx + r.m[1] * ry + r.m[2] * rz;
  const F4 dy = r.m[3] * rx + r.m[4] * ry + r.m[5] * rz;
  const F4 dz = r.m[6] * rx + r.m[7] * ry + r.m[8] * rz;
  const I4 sky = dz >= 0.0f;
  const float lip2 = terrain.lipschitz * terrain.lipschitz;
  const I4 ground = (dz < 0.0f) & (dz * dz > lip2 * (dx * dx + dy * dy));
  if (!All(sky | ground)) return false;  // a ray near the horizon: the general search

  const F4 spacing = Load4(grid_.spacing_data() + i0);
  const F4 sky_radiance = lighting_.sky_radiance * (1.15f - 0.35f * Max4(dz, Splat(0.0f)));
  const F4 sky_share = Clamp01x4(0.5f + dz / spacing);
  const F4 far_ground = Splat(FarGroundRadiance());
  F4 radiance = sky_radiance + (far_ground - sky_radiance) * (1.0f - sky_share);
  F4 t = Splat(std::numeric_limits<float>::infinity());
  if (Any(ground)) {
    // The fast path of HeightGrid::IntersectFast, four rays at once: one root per ray, bracketed
    // by the planes z_max and z_min, Newton from the last hit's tangent plane.
    constexpr float kFastTolM = 1e-4f;
    const F4 dz_g = Select(ground, dz, Splat(-1.0f));
    const F4 inv_descent = -1.0f / dz_g;
    F4 lo = (o_.z - terrain.z_max) * inv_descent, hi = (o_.z - terrain.z_min) * inv_descent;
    t = lo;
    if (*have_hint) {
      const F4 slope = dz_g - hint->gx * dx - hint->gy * dy;
      const F4 guess = (hint->p.z - o_.z + hint->gx * (o_.x - hint->p.x) + hint->gy * (o_.y - hint->p.y)) / slope;
      t = Select((guess > lo) & (guess < hi), guess, lo);
    }
    I4 converged = ~ground;
    F4 h, gx, gy, albedo;
    for (int k = 0; k < 30; ++k) {
      terrain.Sample4(o_.x + t * dx, o_.y + t * dy, &h, &gx, &gy, &albedo);
      const F4 f = o_.z + t * dz_g - h;
      converged |= (Abs4(f) <= kFastTolM) | (hi - lo <= 1e-6f * hi);
      if (All(converged)) break;
      lo = Select(f > 0.0f, t, lo);
      hi = Select(f > 0.0f, hi, t);
      F4 tn = t - f / (dz_g - (gx * dx + gy * dy));
      tn = Select((tn > lo) & (tn < hi), tn, 0.5f * (lo + hi));
      t = Select(converged, t, tn);
    }
    // ShadeGroundInline, four at a time.
    const F4 px = o_.x + t * dx, py = o_.y + t * dy, pz = o_.z + t * dz_g;
    const F4 inv_len = 1.0f / Sqrt4(1.0f + gx * gx + gy * gy);
    const F4 nx = -gx * inv_len, ny = -gy * inv_len, nz = inv_len;
    const F4 cos_view = Max4(Splat(0.05f), Abs4(nx * dx + ny * dy + nz * dz_g));
    const F4 texels = t * spacing * s_.inv_soil_texel_m / cos_view;
    const F4 detail = s_.soil_detail.Sample4(px * s_.inv_soil_texel_m, py * s_.inv_soil_texel_m, texels);
    const F4 sun_fraction = s_.ground_sun.Sample4(px, py);
    const F4 direct = Max4(Splat(0.0f), nx * s_.sun.x + ny * s_.sun.y + nz * s_.sun.z) * sun_fraction;
    F4 shaded = albedo * detail * (lighting_.ambient + direct);
    shaded += (sky_radiance - shaded) * sky_share;
    radiance = Select(ground, shaded, radiance);
    t = Select(ground, t, Splat(std::numeric_limits<float>::infinity()));
    // The last ground hit seeds the next group.
    for (int k = 3; k >= 0; --k) {
      if (ground[k]) {
        *hint = {{px[k], py[k], pz[k]}, gx[k], gy[k]};
        *have_hint = true;
        break;
      }
    }
  }
  const F4 nan = Splat(std::numeric_limits<float>::quiet_NaN());
  if (out.radiance) std::memcpy(out.radiance + i0, &radiance, sizeof(radiance));
  if (out.id) {
    const I4 id = sky & kSkyId;  // kSkyId (-1) where sky, kSoilId (0) elsewhere
    std::memcpy(out.id + i0, &id, sizeof(id));
  }
  const F4 range = Select(sky, nan, t);
  if (out.range_m) std::memcpy(out.range_m + i0, &range, sizeof(range));
  if (out.points_cam_m) {
    const F4 x_m = rx * range, y_m = ry * range, z_m = rz * range;  // NaN where sky
    float* pt = out.points_cam_m + 3 * static_cast<std::size_t>(i0);
    for (int k = 0; k < 4; ++k) {
      pt[3 * k] = x_m[k];
      pt[3 * k + 1] = y_m[k];
      pt[3 * k + 2] = z_m[k];
    }
  }
  return true;
}
#endif

void RenderScene::Impl::Frame::GeneralPixel(int i, int tile, V3 ray_cam, V3 d, GroundHint* hint, bool* have_hint,
                                            float* radiance_out, float* t_out, std::int32_t* id_out) const {
  const V3 o = o_;
  float best_t = std::numeric_limits<float>::infinity();
  int hit_rock = -1;
  GroundSample ground_at_hit;
  const bool ground = s_.terrain.Intersect(o, d, *have_hint ? hint : nullptr, &best_t, &ground_at_hit);
  if (ground) {
    *hint = {o + d * best_t, ground_at_hit.gx, ground_at_hit.gy};
    *have_hint = true;
  } else {
    best_t = std::numeric_limits<float>::infinity();
  }
  const float ground_t = best_t;
  // Rocks, with the pixel's coverage of their silhouettes: a ray passing within half a pixel of
  // an outline blends the two sides by how far it passes (analytic anti-aliasing; the truth
  // maps keep the pixel centre's answer).
  const float spacing = grid_.spacing_rad(i);
  float hit_cover = 1.0f;
  int edge_rock = -1;
  float edge_cover = 0.0f, edge_t = std::numeric_limits<float>::infinity();
  V3 edge_unit{};
  for (int it = tile_begin_[tile]; it < tile_begin_[tile + 1]; ++it) {
    const FrameRock& fr = frame_rocks_[tile_items_[it]];
    // Outside the bounding sphere's cone: most candidates of a tile end here, cheaply.
    if (Dot(fr.dir_cam, ray_cam) < fr.cos_reach) continue;
    const V3 du = fr.a * ray_cam;
    const float aa = Dot(du, du);
    const float tc = -Dot(fr.o_unit, du) / aa;             // closest approach to the unit sphere's centre
    if (tc <= 0.0f || tc - fr.bound_m > best_t) continue;  // behind the camera, or behind the hit
    const V3 pc = fr.o_unit + du * tc;
    const float h2 = Dot(pc, pc);
    if (h2 >= 1.5f) continue;
    const float h = std::sqrt(h2);
    // One pixel in the rock's unit-sphere frame, at the rock.
    const float pixel_unit = spacing * tc * std::sqrt(aa);
    const float cover = Clamp01((1.0f - h) / pixel_unit + 0.5f);
    if (cover <= 0.0f) continue;
    if (h2 < 1.0f) {
      const float t = tc - std::sqrt((1.0f - h2) / aa);
      if (t > 0.0f && t < best_t) {
        best_t = t;
        hit_rock = fr.index;
        hit_cover = cover;
      }
    } else if (tc < edge_t) {
      edge_rock = fr.index;
      edge_cover = cover;
      edge_t = tc;
      edge_unit = pc * (1.0f / h);
    }
  }
  int rover_part = -1;
  V3 rover_normal{};
  if (show_rover_) {
    const V3 o_r = r_rover_world_ * (o - rover_origin_), d_r = r_rover_world_ * d;
    for (int p = 0; p < static_cast<int>(rover_parts_.size()); ++p) {
      float t;
      V3 nrm;
      if (IntersectBox(rover_parts_[p], o_r, d_r, &t, &nrm) && t < best_t) {
        best_t = t;
        rover_part = p;
        rover_normal = nrm;
      }
    }
  }

  // What lies behind a rock's outline: the ground, or the sky (brighter towards the horizon);
  // the horizon itself is blended by the pixel's angular overlap with it.
  auto background = [&]() -> float {
    if (!std::isfinite(ground_t)) {
      const float sky = SkyRadiance(d);
      return sky + (FarGroundRadiance() - sky) * (1.0f - SkyShare(d, spacing));
    }
    const V3 p = o + d * ground_t;
    const float shaded = s_.ShadeGround(p, ground_at_hit, ground_t * spacing, d, lighting_, overlay_);
    const float sky_share = SkyShare(d, spacing);
    return sky_share > 0.0f ? shaded + (SkyRadiance(d) - shaded) * sky_share : shaded;
  };

  float radiance;
  std::int32_t id;
  if (!std::isfinite(best_t)) {
    radiance = background();
    id = kSkyId;
  } else {
    const V3 p = o + d * best_t;
    const float footprint_m = best_t * spacing;
    if (rover_part >= 0) {
      const RoverPart& part = rover_parts_[rover_part];
      float albedo = part.albedo;
      if (part.has_cross && rover_normal.z > 0.5f) {
        const V3 q = r_rover_world_ * (p - rover_origin_);
        const float half_len = 0.5f * static_cast<float>(lsr::kCrossBarLengthM);
        const float half_w = 0.5f * static_cast<float>(lsr::kCrossBarWidthM);
        auto bar = [&](float along, float across) {
          return Smoothstep(half_len + 0.5f * footprint_m, half_len - 0.5f * footprint_m, std::abs(along)) *
                 Smoothstep(half_w + 0.5f * footprint_m, half_w - 0.5f * footprint_m, std::abs(across));
        };
        const float cross = std::max(bar(q.x, q.y), bar(q.y, q.x));
        albedo += (0.92f - albedo) * cross;
      }
      const V3 n_world = r_rover_world_.TransposeTimes(rover_normal);
      radiance = albedo * (lighting_.ambient + std::max(0.0f, Dot(n_world, s_.sun)));
      id = kRoverId;
    } else if (hit_rock >= 0) {
      const RockRender& rock = s_.rocks[hit_rock];
      radiance = s_.ShadeRock(rock, p, footprint_m, d, lighting_);
      if (hit_cover < 1.0f) {
        const float behind = background();
        radiance = behind + (radiance - behind) * hit_cover;
      }
      id = static_cast<std::int32_t>(rock.id);
    } else {
      radiance = background();
      id = kSoilId;
    }
  }
  if (edge_rock >= 0 && rover_part < 0 && edge_t < best_t) {
    const RockRender& rock = s_.rocks[edge_rock];
    const V3 p_edge = rock.FromUnit(edge_unit);
    radiance += (s_.ShadeRock(rock, p_edge, edge_t * spacing, d, lighting_) - radiance) * edge_cover;
  }
  *radiance_out = radiance;
  *t_out = best_t;
  *id_out = id;
}

void RenderScene::Trace(const RayGrid& grid, const Eigen::Isometry3d& T_world_cam, const Lighting& lighting,
                        const SceneOverlay* overlay, const TraceOutput& out) const {
  Impl::Frame(*impl_, grid, T_world_cam, lighting, overlay).Run(out);
}

// ---------------------------------------------------------------------------------------------

RayGrid RayGrid::FromCamera(const CameraModel& camera, int supersample) {
  RayGrid grid;
  const int n = std::max(1, supersample);
  grid.supersample_ = n;
  grid.width_ = camera.width() * n;
  grid.height_ = camera.height() * n;
  const std::size_t count = static_cast<std::size_t>(grid.width_) * grid.height_;
  grid.rays_.resize(3 * count);
  std::vector<Eigen::Vector3d> rays(count);
  for (int y = 0; y < grid.height_; ++y) {
    for (int x = 0; x < grid.width_; ++x) {
      const Eigen::Vector2d pixel((x + 0.5) / n - 0.5, (y + 0.5) / n - 0.5);
      const Eigen::Vector3d ray = camera.Unproject(pixel).normalized();
      const std::size_t i = static_cast<std::size_t>(y) * grid.width_ + x;
      rays[i] = ray;
      for (int c = 0; c < 3; ++c) grid.rays_[3 * i + c] = static_cast<float>(ray[c]);
    }
  }
  grid.rays_x_.resize(count);
  grid.rays_y_.resize(count);
  grid.rays_z_.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    grid.rays_x_[i] = grid.rays_[3 * i];
    grid.rays_y_[i] = grid.rays_[3 * i + 1];
    grid.rays_z_[i] = grid.rays_[3 * i + 2];
  }
  grid.spacing_rad_.resize(count);
  for (int y = 0; y < grid.height_; ++y) {
    for (int x = 0; x < grid.width_; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * grid.width_ + x;
      const int xn = x + 1 < grid.width_ ? x + 1 : x - 1, yn = y + 1 < grid.height_ ? y + 1 : y - 1;
      const double ax =
          std::acos(std::clamp(rays[i].dot(rays[static_cast<std::size_t>(y) * grid.width_ + xn]), -1.0, 1.0));
      const double ay =
          std::acos(std::clamp(rays[i].dot(rays[static_cast<std::size_t>(yn) * grid.width_ + x]), -1.0, 1.0));
      grid.spacing_rad_[i] = static_cast<float>(std::max(ax, ay));
      grid.max_spacing_rad_ = std::max(grid.max_spacing_rad_, grid.spacing_rad_[i]);
    }
  }
  grid.tiles_x_ = (grid.width_ + kTilePx - 1) / kTilePx;
  grid.tiles_y_ = (grid.height_ + kTilePx - 1) / kTilePx;
  grid.tiles_.resize(static_cast<std::size_t>(grid.tiles_x_) * grid.tiles_y_);
  for (int ty = 0; ty < grid.tiles_y_; ++ty) {
    for (int tx = 0; tx < grid.tiles_x_; ++tx) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      const int x1 = std::min(grid.width_, (tx + 1) * kTilePx), y1 = std::min(grid.height_, (ty + 1) * kTilePx);
      for (int y = ty * kTilePx; y < y1; ++y) {
        for (int x = tx * kTilePx; x < x1; ++x) sum += rays[static_cast<std::size_t>(y) * grid.width_ + x];
      }
      const Eigen::Vector3d axis = sum.normalized();
      double half = 0.0;
      for (int y = ty * kTilePx; y < y1; ++y) {
        for (int x = tx * kTilePx; x < x1; ++x) {
          half = std::max(
              half, std::acos(std::clamp(axis.dot(rays[static_cast<std::size_t>(y) * grid.width_ + x]), -1.0, 1.0)));
        }
      }
      TileCone& cone = grid.tiles_[static_cast<std::size_t>(ty) * grid.tiles_x_ + tx];
      for (int c = 0; c < 3; ++c) cone.axis[c] = static_cast<float>(axis[c]);
      cone.half_angle_rad = static_cast<float>(half + 1e-4);
      cone.cos_half = static_cast<float>(std::cos(half + 1e-4));
      cone.sin_half = static_cast<float>(std::sin(half + 1e-4));
    }
  }
  return grid;
}

namespace {

// Inverse of the standard normal CDF (Acklam's rational approximation, |error| < 1.2e-9).
double InverseNormalCdf(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  constexpr double kLow = 0.02425;
  if (p < kLow) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - kLow) return -InverseNormalCdf(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

// 65536 equiprobable quantiles of N(0, 1): one 16-bit draw per sample, two per mt19937 call.
const std::vector<float>& GaussianQuantiles() {
  static const std::vector<float> table = [] {
    std::vector<float> t(65536);
    for (int k = 0; k < 65536; ++k) t[k] = static_cast<float>(InverseNormalCdf((k + 0.5) / 65536.0));
    return t;
  }();
  return table;
}

}  // namespace

double ExposeImage(const float* radiance, int count, double target_mean_dn, double max_gain, double noise_sigma_dn,
                   std::mt19937& rng, std::uint8_t* out) {
  double gain = max_gain;
  if (target_mean_dn > 0.0 && count > 0) {
    // Four float partial sums (vectorizable; each sums at most a quarter of a megapixel).
    float partial[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    int i = 0;
    for (; i + 3 < count; i += 4) {
      for (int k = 0; k < 4; ++k) partial[k] += radiance[i + k];
    }
    double sum = static_cast<double>(partial[0]) + partial[1] + partial[2] + partial[3];
    for (; i < count; ++i) sum += radiance[i];
    const double mean = sum / count;
    if (mean > 0.0) gain = std::min(max_gain, target_mean_dn / mean);
  }
  const float* gauss = GaussianQuantiles().data();
  const float g = static_cast<float>(gain), sigma = static_cast<float>(noise_sigma_dn);
  auto quantize = [](float v) { return static_cast<std::uint8_t>(std::min(255.0f, std::max(0.0f, v + 0.5f))); };
  int i = 0;
  for (; i + 1 < count; i += 2) {
    const std::uint32_t bits = static_cast<std::uint32_t>(rng());
    out[i] = quantize(radiance[i] * g + sigma * gauss[bits & 0xffffu]);
    out[i + 1] = quantize(radiance[i + 1] * g + sigma * gauss[bits >> 16]);
  }
  if (i < count) out[i] = quantize(radiance[i] * g + sigma * gauss[rng() & 0xffffu]);
  return gain;
}

void BoxDownsample(const float* in, int out_width, int out_height, int n, float* out) {
  const int in_width = out_width * n;
  const float scale = 1.0f / static_cast<float>(n * n);
  for (int y = 0; y < out_height; ++y) {
    for (int x = 0; x < out_width; ++x) {
      float sum = 0.0f;
      for (int j = 0; j < n; ++j) {
        const float* row = in + static_cast<std::size_t>(y * n + j) * in_width + x * n;
        for (int k = 0; k < n; ++k) sum += row[k];
      }
      out[static_cast<std::size_t>(y) * out_width + x] = sum * scale;
    }
  }
}

}  // namespace rover
