#include <algorithm>
#include <cmath>
#include <vector>

#include "rover_server/sim/render_scene.h"

namespace rover {

RayGrid RayGrid::FromCamera(const CameraModel& camera, int supersample) {
  RayGrid grid;
  const int n = std::max(1, supersample);
  grid.supersample_ = n;
  grid.width_ = camera.width() * n;
  grid.height_ = camera.height() * n;
  const std::size_t count = static_cast<std::size_t>(grid.width_) * grid.height_;
  grid.rays_.resize(3 * count);
  std::vector<Eigen::Vector3d> rays(count);
  for (int y = 0; y < grid.height_; ++y) {
    for (int x = 0; x < grid.width_; ++x) {
      const Eigen::Vector2d pixel((x + 0.5) / n - 0.5, (y + 0.5) / n - 0.5);
      const Eigen::Vector3d ray = camera.Unproject(pixel).normalized();
      const std::size_t i = static_cast<std::size_t>(y) * grid.width_ + x;
      rays[i] = ray;
      for (int c = 0; c < 3; ++c) grid.rays_[3 * i + c] = static_cast<float>(ray[c]);
    }
  }
  grid.rays_x_.resize(count);
  grid.rays_y_.resize(count);
  grid.rays_z_.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    grid.rays_x_[i] = grid.rays_[3 * i];
    grid.rays_y_[i] = grid.rays_[3 * i + 1];
    grid.rays_z_[i] = grid.rays_[3 * i + 2];
  }
  grid.spacing_rad_.resize(count);
  for (int y = 0; y < grid.height_; ++y) {
    for (int x = 0; x < grid.width_; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * grid.width_ + x;
      const int xn = x + 1 < grid.width_ ? x + 1 : x - 1, yn = y + 1 < grid.height_ ? y + 1 : y - 1;
      const double ax =
          std::acos(std::clamp(rays[i].dot(rays[static_cast<std::size_t>(y) * grid.width_ + xn]), -1.0, 1.0));
      const double ay =
          std::acos(std::clamp(rays[i].dot(rays[static_cast<std::size_t>(yn) * grid.width_ + x]), -1.0, 1.0));
      grid.spacing_rad_[i] = static_cast<float>(std::max(ax, ay));
      grid.max_spacing_rad_ = std::max(grid.max_spacing_rad_, grid.spacing_rad_[i]);
    }
  }
  grid.tiles_x_ = (grid.width_ + kTilePx - 1) / kTilePx;
  grid.tiles_y_ = (grid.height_ + kTilePx - 1) / kTilePx;
  grid.tiles_.resize(static_cast<std::size_t>(grid.tiles_x_) * grid.tiles_y_);
  for (int ty = 0; ty < grid.tiles_y_; ++ty) {
    for (int tx = 0; tx < grid.tiles_x_; ++tx) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      const int x1 = std::min(grid.width_, (tx + 1) * kTilePx), y1 = std::min(grid.height_, (ty + 1) * kTilePx);
      for (int y = ty * kTilePx; y < y1; ++y) {
        for (int x = tx * kTilePx; x < x1; ++x) sum += rays[static_cast<std::size_t>(y) * grid.width_ + x];
      }
      const Eigen::Vector3d axis = sum.normalized();
      double half = 0.0;
      for (int y = ty * kTilePx; y < y1; ++y) {
        for (int x = tx * kTilePx; x < x1; ++x) {
          half = std::max(
              half, std::acos(std::clamp(axis.dot(rays[static_cast<std::size_t>(y) * grid.width_ + x]), -1.0, 1.0)));
        }
      }
      TileCone& cone = grid.tiles_[static_cast<std::size_t>(ty) * grid.tiles_x_ + tx];
      for (int c = 0; c < 3; ++c) cone.axis[c] = static_cast<float>(axis[c]);
      cone.half_angle_rad = static_cast<float>(half + 1e-4);
      cone.cos_half = static_cast<float>(std::cos(half + 1e-4));
      cone.sin_half = static_cast<float>(std::sin(half + 1e-4));
    }
  }
  return grid;
}

}  // namespace rover
