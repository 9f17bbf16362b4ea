#include "rover_server/planning/map_obstacles.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "rover_server/planning/planning_options.h"

namespace rover {
namespace {

constexpr float kUnknown = std::numeric_limits<float>::quiet_NaN();

// The ground of the world frame: the plane the rover's wheels started on. The local ground
// estimate never rises above it, so that a rock-covered neighbourhood (where most seen cells are
// rock) still has its rocks stand out.
constexpr double kWorldGroundZ = 0.0;

}  // namespace

StatusOr<MapObstacleFinder> MapObstacleFinder::Create(const proto::MapObstacleOptions& options,
                                                      const proto::PlanningRoverGeometry& rover) {
  proto::PlanningOptions all = DefaultPlanningOptions();
  *all.mutable_map_obstacles() = options;
  *all.mutable_rover() = rover;
  if (Status s = ValidatePlanningOptions(all); !s.ok()) return s;
  return MapObstacleFinder(options, options.min_height_m() > 0.0 ? options.min_height_m() : rover.wheel_radius_m());
}

MapObstacleFinder::MapObstacleFinder(const proto::MapObstacleOptions& options, double min_height_m)
    : options_(options), min_height_m_(min_height_m) {}

std::vector<Obstacle> MapObstacleFinder::FromTerrainMap(const std::vector<Eigen::Vector3f>& points_rover_m,
                                                        const Pose2& T_world_rover, std::uint32_t first_id) const {
  std::vector<Eigen::Vector3f> world;
  world.reserve(points_rover_m.size());
  const float c = static_cast<float>(std::cos(T_world_rover.yaw_rad)), s = static_cast<float>(std::sin(T_world_rover.yaw_rad));
  for (const Eigen::Vector3f& p : points_rover_m) {
    world.emplace_back(static_cast<float>(T_world_rover.x_m) + c * p.x() - s * p.y(),
                       static_cast<float>(T_world_rover.y_m) + s * p.x() + c * p.y(), p.z());
  }
  return FromWorldPoints(world, T_world_rover, first_id);
}

std::vector<Obstacle> MapObstacleFinder::FromWorldPoints(const std::vector<Eigen::Vector3f>& points_world_m,
                                                         const Pose2& rover_world, std::uint32_t first_id) const {
  grid_ = Grid();
  grid_.cell_m = options_.cell_m();
  const double cell = options_.cell_m();
  const double range2 = options_.max_range_m() * options_.max_range_m();
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(points_world_m.size());
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const Eigen::Vector3f& p : points_world_m) {
    if (!p.allFinite()) continue;
    if (range2 > 0.0 && (Eigen::Vector2d(p.x(), p.y()) - Eigen::Vector2d(rover_world.x_m, rover_world.y_m)).squaredNorm() > range2) {
      continue;
    }
    pts.push_back(p);
    x0 = std::min<double>(x0, p.x()), x1 = std::max<double>(x1, p.x());
    y0 = std::min<double>(y0, p.y()), y1 = std::max<double>(y1, p.y());
  }
  if (pts.empty()) return {};
  // A grid of at most 40 m square: the yard; points beyond are mismatches or other worlds.
  constexpr double kMaxSpan = 40.0;
  x1 = std::min(x1, x0 + kMaxSpan), y1 = std::min(y1, y0 + kMaxSpan);
  grid_.x_min_m = std::floor(x0 / cell) * cell;
  grid_.y_min_m = std::floor(y0 / cell) * cell;
  grid_.cols = static_cast<int>(std::floor((x1 - grid_.x_min_m) / cell)) + 1;
  grid_.rows = static_cast<int>(std::floor((y1 - grid_.y_min_m) / cell)) + 1;
  const std::size_t n = static_cast<std::size_t>(grid_.cols) * grid_.rows;
  grid_.max_z_m.assign(n, kUnknown);
  grid_.ground_z_m.assign(n, kUnknown);
  grid_.obstacle.assign(n, 0);
  std::vector<std::uint32_t> count(n, 0);
  for (const Eigen::Vector3f& p : pts) {
    const int i = static_cast<int>(std::floor((p.x() - grid_.x_min_m) / cell));
    const int j = static_cast<int>(std::floor((p.y() - grid_.y_min_m) / cell));
    if (i < 0 || j < 0 || i >= grid_.cols || j >= grid_.rows) continue;
    const std::size_t k = static_cast<std::size_t>(j) * grid_.cols + i;
    ++count[k];
    if (!(grid_.max_z_m[k] >= p.z())) grid_.max_z_m[k] = p.z();
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (count[k] < options_.min_points_per_cell()) grid_.max_z_m[k] = kUnknown;
  }
  // Local ground: blocks of half the window, each taking the percentile of the known cells in its
  // 3x3 block neighbourhood (one window and a half across), capped by the world's ground plane.
  const int block = std::max(1, static_cast<int>(std::round(0.5 * options_.ground_window_m() / cell)));
  const int bcols = (grid_.cols + block - 1) / block, brows = (grid_.rows + block - 1) / block;
  std::vector<float> heights;
  for (int bj = 0; bj < brows; ++bj) {
    for (int bi = 0; bi < bcols; ++bi) {
      heights.clear();
      for (int j = std::max(0, (bj - 1) * block); j < std::min(grid_.rows, (bj + 2) * block); ++j) {
        for (int i = std::max(0, (bi - 1) * block); i < std::min(grid_.cols, (bi + 2) * block); ++i) {
          const float z = grid_.max_z_m[static_cast<std::size_t>(j) * grid_.cols + i];
          if (std::isfinite(z)) heights.push_back(z);
        }
      }
      float ground = static_cast<float>(kWorldGroundZ);
      if (heights.size() >= 4) {
        const std::size_t q = static_cast<std::size_t>(options_.ground_percentile() * (heights.size() - 1));
        std::nth_element(heights.begin(), heights.begin() + static_cast<std::ptrdiff_t>(q), heights.end());
        ground = std::min(heights[q], ground);
      }
      for (int j = bj * block; j < std::min(grid_.rows, (bj + 1) * block); ++j) {
        for (int i = bi * block; i < std::min(grid_.cols, (bi + 1) * block); ++i) {
          const std::size_t k = static_cast<std::size_t>(j) * grid_.cols + i;
          grid_.ground_z_m[k] = ground;
          if (std::isfinite(grid_.max_z_m[k]) && grid_.max_z_m[k] - ground > min_height_m_) grid_.obstacle[k] = 1;
        }
      }
    }
  }
  // 8-connected clusters of obstacle cells, each fitted by its principal axes.
  std::vector<Obstacle> out;
  std::vector<std::uint8_t> seen(n, 0);
  std::vector<int> stack, members;
  for (std::size_t start = 0; start < n; ++start) {
    if (!grid_.obstacle[start] || seen[start]) continue;
    members.clear();
    stack.assign(1, static_cast<int>(start));
    seen[start] = 1;
    while (!stack.empty()) {
      const int k = stack.back();
      stack.pop_back();
      members.push_back(k);
      const int i = k % grid_.cols, j = k / grid_.cols;
      for (int dj = -1; dj <= 1; ++dj) {
        for (int di = -1; di <= 1; ++di) {
          const int ii = i + di, jj = j + dj;
          if (ii < 0 || jj < 0 || ii >= grid_.cols || jj >= grid_.rows) continue;
          const std::size_t kk = static_cast<std::size_t>(jj) * grid_.cols + ii;
          if (grid_.obstacle[kk] && !seen[kk]) seen[kk] = 1, stack.push_back(static_cast<int>(kk));
        }
      }
    }
    if (members.size() < options_.min_cells()) continue;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int k : members) {
      mean += Eigen::Vector2d(grid_.x_min_m + (k % grid_.cols + 0.5) * cell, grid_.y_min_m + (k / grid_.cols + 0.5) * cell);
    }
    mean /= static_cast<double>(members.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (int k : members) {
      const Eigen::Vector2d d =
          Eigen::Vector2d(grid_.x_min_m + (k % grid_.cols + 0.5) * cell, grid_.y_min_m + (k / grid_.cols + 0.5) * cell) - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    const Eigen::Vector2d major = eig.eigenvectors().col(1);
    const double theta = std::atan2(major.y(), major.x());
    const double c = std::cos(theta), s = std::sin(theta);
    // Extents of the cells' corners along the axes, centred on the box's middle.
    double u0 = 1e300, u1 = -1e300, v0 = 1e300, v1 = -1e300;
    std::vector<Eigen::Vector2d> corners;
    corners.reserve(members.size() * 4);
    for (int k : members) {
      const double cx = grid_.x_min_m + (k % grid_.cols) * cell, cy = grid_.y_min_m + (k / grid_.cols) * cell;
      for (int q = 0; q < 4; ++q) corners.emplace_back(cx + (q & 1) * cell, cy + ((q >> 1) & 1) * cell);
    }
    for (const auto& p : corners) {
      const double u = c * p.x() + s * p.y(), v = -s * p.x() + c * p.y();
      u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
    const double cu = 0.5 * (u0 + u1), cv = 0.5 * (v0 + v1);
    const Eigen::Vector2d center(c * cu - s * cv, s * cu + c * cv);
    const double hu = 0.5 * (u1 - u0), hv = 0.5 * (v1 - v0);
    const std::uint32_t id = first_id + static_cast<std::uint32_t>(out.size());
    if (hu > options_.ellipse_ratio() * hv) {
      // The box's aspect ratio, scaled to hold every corner.
      double scale = 0.0;
      for (const auto& p : corners) {
        const Eigen::Vector2d d = p - center;
        const double u = c * d.x() + s * d.y(), v = -s * d.x() + c * d.y();
        scale = std::max(scale, std::sqrt(u * u / (hu * hu) + v * v / (hv * hv)));
      }
      out.push_back(Obstacle::Ellipse(center, hu * scale + options_.outline_margin_m(),
                                      hv * scale + options_.outline_margin_m(), theta, id, Obstacle::Source::kMap));
    } else {
      double r = 0.0;
      for (const auto& p : corners) r = std::max(r, (p - center).norm());
      out.push_back(Obstacle::Circle(center, r + options_.outline_margin_m(), id, Obstacle::Source::kMap));
    }
  }
  return out;
}

std::vector<Obstacle> MergeObstacleSources(const std::vector<Obstacle>& operator_obstacles,
                                           const std::vector<Obstacle>& map_obstacles, double same_obstacle_m) {
  std::vector<Obstacle> out;
  for (const Obstacle& o : operator_obstacles) {
    if (o.IsValid()) out.push_back(o);
  }
  const std::size_t operators = out.size();
  for (const Obstacle& m : map_obstacles) {
    if (!m.IsValid()) continue;
    bool known = false;
    for (std::size_t i = 0; i < operators && !known; ++i) known = Grown(out[i], same_obstacle_m).Contains(m.center_m);
    if (!known) out.push_back(m);
  }
  return out;
}

}  // namespace rover
