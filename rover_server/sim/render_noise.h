#pragma once

// Value noise for the renderer's procedural textures: hashed lattice values, 2-D noise for the
// soil, and a periodic 3-D volume for the rocks' solid texture.

#include <cstdint>
#include <vector>

#include "rover_server/sim/render_math.h"

namespace rover {
namespace render {

inline std::uint64_t Mix64(std::uint64_t z) {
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
float ValueNoise2(std::uint64_t seed, double x, double y, std::int64_t period = 0);

// A periodic lattice of random values for the rocks' solid (3D) texture.
class NoiseVolume {
 public:
  static constexpr int kSize = 32;
  explicit NoiseVolume(std::uint64_t seed);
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

}  // namespace render
}  // namespace rover
