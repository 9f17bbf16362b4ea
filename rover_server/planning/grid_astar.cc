#include "rover_server/planning/grid_astar.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <queue>

namespace rover {
namespace {

// Smallest t in [0, 1] at which a + t (b - a) is inside `o`, or 2 (the level is a quadratic in t).
double FirstInside(const Obstacle& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const double ax = o.shape == Obstacle::Shape::kCircle ? o.radius_m : o.semi_major_m;
  const double bx = o.shape == Obstacle::Shape::kCircle ? o.radius_m : o.semi_minor_m;
  const double c = std::cos(o.orientation_rad), s = std::sin(o.orientation_rad);
  const Eigen::Vector2d d0 = a - o.center_m, dd = b - a;
  const double x0 = (c * d0.x() + s * d0.y()) / ax, y0 = (-s * d0.x() + c * d0.y()) / bx;
  const double dx = (c * dd.x() + s * dd.y()) / ax, dy = (-s * dd.x() + c * dd.y()) / bx;
  const double A = dx * dx + dy * dy, B = 2.0 * (x0 * dx + y0 * dy), C = x0 * x0 + y0 * y0 - 1.0;
  if (C < 0.0) return 0.0;
  if (A < 1e-18) return 2.0;
  const double disc = B * B - 4.0 * A * C;
  if (disc <= 0.0) return 2.0;
  const double t = (-B - std::sqrt(disc)) / (2.0 * A);
  return (t >= 0.0 && t <= 1.0) ? t : 2.0;
}

}  // namespace

bool SegmentIsFree(const std::vector<Obstacle>& blocked, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  for (const Obstacle& o : blocked) {
    if (FirstInside(o, a, b) <= 1.0) return false;
  }
  return true;
}

GridPath PlanGridPath(const Yard& yard, const std::vector<Obstacle>& blocked, const Eigen::Vector2d& start_m,
                      const Eigen::Vector2d& goal_m, double cell_m, double margin_m) {
  GridPath out;
  if (!yard.IsValid() || !(cell_m > 0.0) || !start_m.allFinite() || !goal_m.allFinite()) return out;
  const int nx = static_cast<int>(std::ceil((yard.max_x_m - yard.min_x_m) / cell_m));
  const int ny = static_cast<int>(std::ceil((yard.max_y_m - yard.min_y_m) / cell_m));
  if (nx <= 0 || ny <= 0 || static_cast<long long>(nx) * ny > 4'000'000) return out;
  auto center = [&](int i, int j) {
    return Eigen::Vector2d(yard.min_x_m + (i + 0.5) * cell_m, yard.min_y_m + (j + 0.5) * cell_m);
  };
  // Free cells: inside the yard's margin, then each outline rasterised over its bounding box.
  std::vector<std::uint8_t> free(static_cast<std::size_t>(nx) * ny, 0);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) free[static_cast<std::size_t>(j) * nx + i] = yard.Contains(center(i, j), margin_m);
  }
  for (const Obstacle& o : blocked) {
    const double r = o.BoundingRadius();
    const int i0 = std::max(0, static_cast<int>(std::floor((o.center_m.x() - r - yard.min_x_m) / cell_m)));
    const int i1 = std::min(nx - 1, static_cast<int>(std::floor((o.center_m.x() + r - yard.min_x_m) / cell_m)));
    const int j0 = std::max(0, static_cast<int>(std::floor((o.center_m.y() - r - yard.min_y_m) / cell_m)));
    const int j1 = std::min(ny - 1, static_cast<int>(std::floor((o.center_m.y() + r - yard.min_y_m) / cell_m)));
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        if (o.Contains(center(i, j))) free[static_cast<std::size_t>(j) * nx + i] = 0;
      }
    }
  }
  auto cell_of = [&](const Eigen::Vector2d& p, int* i, int* j) {
    *i = std::clamp(static_cast<int>(std::floor((p.x() - yard.min_x_m) / cell_m)), 0, nx - 1);
    *j = std::clamp(static_cast<int>(std::floor((p.y() - yard.min_y_m) / cell_m)), 0, ny - 1);
  };
  int si, sj, gi, gj;
  cell_of(start_m, &si, &sj);
  cell_of(goal_m, &gi, &gj);
  // The start and goal cells count as free (their centres may sit a little inside a boundary the
  // points themselves are outside of).
  free[static_cast<std::size_t>(sj) * nx + si] = 1;
  free[static_cast<std::size_t>(gj) * nx + gi] = 1;
  const std::size_t n = free.size();
  std::vector<double> g(n, std::numeric_limits<double>::infinity());
  std::vector<int> parent(n, -1);
  std::vector<std::uint8_t> closed(n, 0);
  auto h = [&](int i, int j) {
    const double dx = std::abs(i - gi), dy = std::abs(j - gj);
    return cell_m * (std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy));
  };
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  const int s = sj * nx + si, goal = gj * nx + gi;
  g[s] = 0.0;
  open.push({h(si, sj), s});
  while (!open.empty()) {
    const int k = open.top().second;
    open.pop();
    if (closed[k]) continue;
    closed[k] = 1;
    ++out.expanded;
    if (k == goal) break;
    const int i = k % nx, j = k / nx;
    for (int dj = -1; dj <= 1; ++dj) {
      for (int di = -1; di <= 1; ++di) {
        if (di == 0 && dj == 0) continue;
        const int ii = i + di, jj = j + dj;
        if (ii < 0 || jj < 0 || ii >= nx || jj >= ny) continue;
        const int kk = jj * nx + ii;
        if (!free[kk] || closed[kk]) continue;
        // No corner cutting past a blocked cell.
        if (di != 0 && dj != 0 && (!free[j * nx + ii] || !free[jj * nx + i])) continue;
        const double cost = g[k] + cell_m * ((di != 0 && dj != 0) ? std::sqrt(2.0) : 1.0);
        if (cost < g[kk]) {
          g[kk] = cost;
          parent[kk] = k;
          open.push({cost + h(ii, jj), kk});
        }
      }
    }
  }
  if (!closed[goal]) return out;
  std::vector<int> cells;
  for (int k = goal; k != -1; k = parent[k]) cells.push_back(k);
  std::reverse(cells.begin(), cells.end());
  out.points_m.push_back(start_m);
  for (std::size_t c = 1; c + 1 < cells.size(); ++c) out.points_m.push_back(center(cells[c] % nx, cells[c] / nx));
  out.points_m.push_back(goal_m);
  for (std::size_t c = 1; c < out.points_m.size(); ++c) out.length_m += (out.points_m[c] - out.points_m[c - 1]).norm();
  out.found = true;
  return out;
}

std::vector<Eigen::Vector2d> ShortcutPath(const std::vector<Obstacle>& blocked, const std::vector<Eigen::Vector2d>& path) {
  if (path.size() <= 2) return path;
  std::vector<Eigen::Vector2d> out{path.front()};
  std::size_t at = 0;
  while (at + 1 < path.size()) {
    std::size_t next = at + 1;
    for (std::size_t k = path.size() - 1; k > at + 1; --k) {
      if (SegmentIsFree(blocked, path[at], path[k])) {
        next = k;
        break;
      }
    }
    out.push_back(path[next]);
    at = next;
  }
  return out;
}

}  // namespace rover
