#include "rover_server/perception/height_grid.h"

#include <algorithm>
#include <cmath>

namespace rover {

HeightGrid::HeightGrid(double cell_m, double x_min_m, double x_max_m, double y_min_m, double y_max_m)
    : cell_m_(cell_m), x_min_(x_min_m), y_min_(y_min_m),
      cols_(std::max(1, static_cast<int>(std::ceil((x_max_m - x_min_m) / cell_m)))),
      rows_(std::max(1, static_cast<int>(std::ceil((y_max_m - y_min_m) / cell_m)))),
      max_z_(static_cast<std::size_t>(cols_) * rows_, std::numeric_limits<float>::quiet_NaN()),
      count_(static_cast<std::size_t>(cols_) * rows_, 0) {}

int HeightGrid::Index(double x, double y) const {
  const int c = static_cast<int>(std::floor((x - x_min_) / cell_m_));
  const int r = static_cast<int>(std::floor((y - y_min_) / cell_m_));
  if (c < 0 || r < 0 || c >= cols_ || r >= rows_) return -1;
  return r * cols_ + c;
}

void HeightGrid::Add(const Eigen::Vector3f& p) {
  if (!p.allFinite()) return;
  const int i = Index(p.x(), p.y());
  if (i < 0) return;
  max_z_[i] = count_[i] == 0 ? p.z() : std::max(max_z_[i], p.z());
  ++count_[i];
}

float HeightGrid::MaxHeightAt(double x, double y) const {
  const int i = Index(x, y);
  return i < 0 ? std::numeric_limits<float>::quiet_NaN() : max_z_[i];
}

std::uint32_t HeightGrid::CountAt(double x, double y) const {
  const int i = Index(x, y);
  return i < 0 ? 0 : count_[i];
}

std::size_t HeightGrid::known_cells() const {
  return static_cast<std::size_t>(std::count_if(count_.begin(), count_.end(), [](std::uint32_t c) { return c > 0; }));
}

}  // namespace rover
