#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rover {

// Successive terrain maps placed in one frame by the pose estimate (thesis 3.3: "incrementally
// generating a world terrain map"). Points are merged into voxels (mean position, count), and
// memory is bounded: past max_voxels, the voxels farthest from the latest rover position go.
class WorldMap {
 public:
  struct Voxel {
    Eigen::Vector3f sum_m = Eigen::Vector3f::Zero();
    std::uint32_t count = 0;
    Eigen::Vector3f mean_m() const { return sum_m / static_cast<float>(count); }
  };

  WorldMap(double voxel_m, std::size_t max_voxels) : voxel_m_(voxel_m), max_voxels_(max_voxels) {}

  // Adds rover-frame points seen from T_world_rover.
  void Insert(const Eigen::Isometry3d& T_world_rover, const std::vector<Eigen::Vector3f>& points_rover_m);

  std::size_t size() const { return voxels_.size(); }
  std::size_t maps_inserted() const { return maps_; }
  // Voxel means, in no particular order.
  std::vector<Eigen::Vector3f> Points() const;

  // The voxels as they stand (sums and counts), and the map rebuilt from them: what a restart of
  // the server keeps. Restore replaces the map; voxels with no points are skipped.
  std::vector<Voxel> Voxels() const;
  void Restore(const std::vector<Voxel>& voxels, std::size_t maps_inserted);

 private:
  static std::int64_t Key(int x, int y, int z);
  double voxel_m_;
  std::size_t max_voxels_;
  std::size_t maps_ = 0;
  std::unordered_map<std::int64_t, Voxel> voxels_;
};

}  // namespace rover
