#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

namespace rover::testing {

// Ground ahead of a rover with four rocks on it, in the rover frame (x forward, z up), sampled at
// `count` random points: what a terrain map of the thesis's figs. 3.12-3.13 holds. For the
// registration's tests and benchmarks.
inline std::vector<Eigen::Vector3f> TerrainCloud(int count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0.3, 2.0), uy(-1.0, 1.0);
  const Eigen::Vector3d rocks[] = {{0.8, 0.3, 0.12}, {1.3, -0.4, 0.18}, {1.7, 0.5, 0.1}, {0.6, -0.6, 0.08}};
  std::vector<Eigen::Vector3f> cloud;
  for (int i = 0; i < count; ++i) {
    const double x = ux(rng), y = uy(rng);
    double z = 0.02 * std::sin(4.0 * x) * std::cos(3.0 * y);
    for (const Eigen::Vector3d& r : rocks) {
      const double d2 = (x - r.x()) * (x - r.x()) + (y - r.y()) * (y - r.y());
      if (d2 < r.z() * r.z()) z = std::max(z, std::sqrt(r.z() * r.z() - d2));
    }
    cloud.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
  }
  return cloud;
}

}  // namespace rover::testing
