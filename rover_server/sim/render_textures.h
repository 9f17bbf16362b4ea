#pragma once

// The renderer's surface textures: a footprint-filtered mip texture, and the soil's albedo and
// fine grain built from value noise. Internal to rover_sim_cameras.

#include <cstdint>
#include <vector>

#include "rover_server/sim/render_height_grid.h"
#include "rover_server/sim/render_math.h"

namespace rover {

class SimWorld;

namespace render {

// A periodic square texture with a mip chain, sampled trilinearly by footprint so that detail
// finer than a pixel averages out instead of aliasing. Texels are 8-bit over [0.5, 1.5): a
// multiplicative detail around 1, a quarter of the cache footprint of floats.
class MipTexture {
 public:
  // Level 0 is `base` (size x size, a power of two), each next level the 2x2 mean of the last.
  void Build(const std::vector<float>& base, int size);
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

// The soil's low-frequency albedo (softness, mottling, the lab floor beyond the yard) into the
// terrain grid's nodes, and its tiled fine grain into `soil_detail`.
void BuildSoil(const SimWorld& world, HeightGrid* terrain, MipTexture* soil_detail);

}  // namespace render
}  // namespace rover
