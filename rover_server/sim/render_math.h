#pragma once

// Small float vector maths for the renderer's per-pixel loops, scalar and four-wide (Eigen's
// expression templates buy nothing at this size and cost compile time). Internal to
// rover_sim_cameras; all inline, so each renderer file's hot loops keep it in registers.

#include <cmath>
#include <cstdint>
#include <cstring>

#include <Eigen/Core>

#if defined(__SSE2__)
#include <emmintrin.h>
#define ROVER_RENDER_SSE 1
#else
#define ROVER_RENDER_SSE 0
#endif

namespace rover {
namespace render {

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
inline M3 ToM3(const Eigen::Matrix3d& r) {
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

}  // namespace render
}  // namespace rover
