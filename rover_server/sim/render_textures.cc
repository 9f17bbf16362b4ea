#include "rover_server/sim/render_textures.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <utility>

#include "rover_server/sim/render_noise.h"
#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace render {

void MipTexture::Build(const std::vector<float>& base, int size) {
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

void BuildSoil(const SimWorld& world, HeightGrid* grid, MipTexture* soil_detail) {
  HeightGrid& terrain = *grid;
  const std::uint64_t seed = Mix64(world.spec().random().seed() ^ 0x50117ull);
  const float base = static_cast<float>(world.soil_albedo());
  // Low frequency: softer simulant a little brighter, and mottling at 0.15-1.5 m. The lab floor
  // around the yard is lighter and even; the soil meets it over a couple of centimetres.
  const float floor = static_cast<float>(RenderScene::kLabFloorAlbedo);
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
  soil_detail->Build(detail, kSize);
}

}  // namespace render
}  // namespace rover
