#include "rover_server/perception/world_map.h"

#include <algorithm>
#include <cmath>

namespace rover {

std::int64_t WorldMap::Key(int x, int y, int z) {
  // 21 bits a coordinate: +-1 million voxels, far beyond any yard.
  const auto pack = [](int v) { return static_cast<std::int64_t>(v + (1 << 20)) & ((1 << 21) - 1); };
  return (pack(x) << 42) | (pack(y) << 21) | pack(z);
}

void WorldMap::Insert(const Eigen::Isometry3d& T_world_rover, const std::vector<Eigen::Vector3f>& points) {
  const Eigen::Isometry3f T = T_world_rover.cast<float>();
  const float inverse = static_cast<float>(1.0 / voxel_m_);
  for (const Eigen::Vector3f& p_rover : points) {
    if (!p_rover.allFinite()) continue;
    const Eigen::Vector3f p = T * p_rover;
    Voxel& v = voxels_[Key(static_cast<int>(std::floor(p.x() * inverse)), static_cast<int>(std::floor(p.y() * inverse)),
                           static_cast<int>(std::floor(p.z() * inverse)))];
    v.sum_m += p;
    ++v.count;
  }
  ++maps_;
  if (voxels_.size() <= max_voxels_) return;
  // Over budget: keep the max_voxels nearest to where the rover is now.
  const Eigen::Vector3f here = T.translation();
  std::vector<std::pair<float, std::int64_t>> by_distance;
  by_distance.reserve(voxels_.size());
  for (const auto& [key, voxel] : voxels_) by_distance.emplace_back((voxel.mean_m() - here).squaredNorm(), key);
  std::nth_element(by_distance.begin(), by_distance.begin() + static_cast<std::ptrdiff_t>(max_voxels_), by_distance.end());
  for (std::size_t i = max_voxels_; i < by_distance.size(); ++i) voxels_.erase(by_distance[i].second);
}

std::vector<Eigen::Vector3f> WorldMap::Points() const {
  std::vector<Eigen::Vector3f> out;
  out.reserve(voxels_.size());
  for (const auto& [key, voxel] : voxels_) out.push_back(voxel.mean_m());
  return out;
}

std::vector<WorldMap::Voxel> WorldMap::Voxels() const {
  std::vector<Voxel> out;
  out.reserve(voxels_.size());
  for (const auto& [key, voxel] : voxels_) out.push_back(voxel);
  return out;
}

void WorldMap::Restore(const std::vector<Voxel>& voxels, std::size_t maps_inserted) {
  voxels_.clear();
  const float inverse = static_cast<float>(1.0 / voxel_m_);
  for (const Voxel& v : voxels) {
    if (v.count == 0 || !v.sum_m.allFinite()) continue;
    // The mean lies inside the voxel its points fell in, so it finds the same key again.
    const Eigen::Vector3f p = v.mean_m();
    voxels_[Key(static_cast<int>(std::floor(p.x() * inverse)), static_cast<int>(std::floor(p.y() * inverse)),
                static_cast<int>(std::floor(p.z() * inverse)))] = v;
    if (voxels_.size() >= max_voxels_) break;
  }
  maps_ = maps_inserted;
}

}  // namespace rover
