#include "rover_server/sim/render_noise.h"

#include <cmath>

namespace rover {
namespace render {

float ValueNoise2(std::uint64_t seed, double x, double y, std::int64_t period) {
  const double fx = std::floor(x), fy = std::floor(y);
  std::int64_t i = static_cast<std::int64_t>(fx), j = static_cast<std::int64_t>(fy);
  const float tx = Fade(static_cast<float>(x - fx)), ty = Fade(static_cast<float>(y - fy));
  auto wrap = [period](std::int64_t v) { return period > 0 ? ((v % period) + period) % period : v; };
  const float v00 = LatticeValue(seed, wrap(i), wrap(j)), v10 = LatticeValue(seed, wrap(i + 1), wrap(j));
  const float v01 = LatticeValue(seed, wrap(i), wrap(j + 1)), v11 = LatticeValue(seed, wrap(i + 1), wrap(j + 1));
  const float a = v00 + (v10 - v00) * tx, b = v01 + (v11 - v01) * tx;
  return a + (b - a) * ty;
}

NoiseVolume::NoiseVolume(std::uint64_t seed) : values_(kSize * kSize * kSize) {
  for (int k = 0; k < kSize; ++k) {
    for (int j = 0; j < kSize; ++j) {
      for (int i = 0; i < kSize; ++i) values_[(k * kSize + j) * kSize + i] = LatticeValue(seed, i, j, k);
    }
  }
}

}  // namespace render
}  // namespace rover
