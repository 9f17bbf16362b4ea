#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

namespace rover {

// A 2.5-D grid of the terrain around the rover for the planners: the highest point seen in each
// cell. Rover frame (x forward, y left, z up), cells of cell_m covering [x_min, x_max) x
// [y_min, y_max); cells without points are unknown (NaN).
class HeightGrid {
 public:
  HeightGrid(double cell_m, double x_min_m, double x_max_m, double y_min_m, double y_max_m);

  void Add(const Eigen::Vector3f& p_rover_m);
  // NaN when unknown or outside the grid.
  float MaxHeightAt(double x_m, double y_m) const;
  std::uint32_t CountAt(double x_m, double y_m) const;

  int cols() const { return cols_; }
  int rows() const { return rows_; }
  double cell_m() const { return cell_m_; }
  std::size_t known_cells() const;

 private:
  int Index(double x_m, double y_m) const;  // -1 outside
  double cell_m_, x_min_, y_min_;
  int cols_, rows_;
  std::vector<float> max_z_;
  std::vector<std::uint32_t> count_;
};

}  // namespace rover
