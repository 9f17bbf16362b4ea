#include "rover_server/lab/astar_reference.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

#include "rover_server/sim/world.h"

namespace rover {
namespace {

struct Grid {
  int cols = 0, rows = 0;
  double cell_m = 0.02;
  std::vector<std::uint8_t> blocked;
  bool Blocked(int i, int j) const { return i < 0 || j < 0 || i >= cols || j >= rows || blocked[j * cols + i]; }
  Eigen::Vector2d Center(int i, int j) const { return {(i + 0.5) * cell_m, (j + 0.5) * cell_m}; }
};

// Whether the straight segment between two cells' centres crosses only free cells.
bool LineOfSight(const Grid& g, int i0, int j0, int i1, int j1) {
  const int steps = std::max(std::abs(i1 - i0), std::abs(j1 - j0)) * 2 + 1;
  for (int k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) / steps;
    const int i = static_cast<int>(std::lround(i0 + t * (i1 - i0)));
    const int j = static_cast<int>(std::lround(j0 + t * (j1 - j0)));
    if (g.Blocked(i, j)) return false;
  }
  return true;
}

}  // namespace

std::optional<AStarPath> AStarShortestPath(const std::vector<ForbiddenDisc>& discs, double size_x_m, double size_y_m,
                                           const Eigen::Vector2d& start_m, const Eigen::Vector2d& goal_m,
                                           const AStarOptions& options) {
  Grid g;
  g.cell_m = options.cell_m;
  g.cols = static_cast<int>(std::ceil(size_x_m / g.cell_m));
  g.rows = static_cast<int>(std::ceil(size_y_m / g.cell_m));
  if (g.cols <= 0 || g.rows <= 0) return std::nullopt;
  g.blocked.assign(static_cast<std::size_t>(g.cols) * g.rows, 0);
  for (int j = 0; j < g.rows; ++j) {
    for (int i = 0; i < g.cols; ++i) {
      const Eigen::Vector2d c = g.Center(i, j);
      const double m = options.yard_margin_m;
      if (c.x() < m || c.y() < m || c.x() > size_x_m - m || c.y() > size_y_m - m) g.blocked[j * g.cols + i] = 1;
    }
  }
  for (const ForbiddenDisc& d : discs) {
    const int i0 = std::max(0, static_cast<int>((d.center_m.x() - d.radius_m) / g.cell_m) - 1);
    const int i1 = std::min(g.cols - 1, static_cast<int>((d.center_m.x() + d.radius_m) / g.cell_m) + 1);
    const int j0 = std::max(0, static_cast<int>((d.center_m.y() - d.radius_m) / g.cell_m) - 1);
    const int j1 = std::min(g.rows - 1, static_cast<int>((d.center_m.y() + d.radius_m) / g.cell_m) + 1);
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        if ((g.Center(i, j) - d.center_m).norm() < d.radius_m) g.blocked[j * g.cols + i] = 1;
      }
    }
  }
  auto cell_of = [&](const Eigen::Vector2d& p, int* i, int* j) {
    *i = std::clamp(static_cast<int>(p.x() / g.cell_m), 0, g.cols - 1);
    *j = std::clamp(static_cast<int>(p.y() / g.cell_m), 0, g.rows - 1);
  };
  int si, sj, gi, gj;
  cell_of(start_m, &si, &sj);
  cell_of(goal_m, &gi, &gj);
  if (g.Blocked(si, sj) || g.Blocked(gi, gj)) return std::nullopt;

  const std::size_t n = g.blocked.size();
  std::vector<double> cost(n, std::numeric_limits<double>::infinity());
  std::vector<int> parent(n, -1);
  std::vector<std::uint8_t> closed(n, 0);
  auto h = [&](int i, int j) {
    const double dx = std::abs(i - gi), dy = std::abs(j - gj);
    return (std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy));
  };
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  const int start = sj * g.cols + si, target = gj * g.cols + gi;
  cost[start] = 0.0;
  open.push({h(si, sj), start});
  while (!open.empty()) {
    const int at = open.top().second;
    open.pop();
    if (closed[at]) continue;
    closed[at] = 1;
    if (at == target) break;
    const int ai = at % g.cols, aj = at / g.cols;
    for (int dj = -1; dj <= 1; ++dj) {
      for (int di = -1; di <= 1; ++di) {
        if (di == 0 && dj == 0) continue;
        const int ni = ai + di, nj = aj + dj;
        if (g.Blocked(ni, nj)) continue;
        // No corner cutting between two blocked cells.
        if (di != 0 && dj != 0 && (g.Blocked(ai + di, aj) || g.Blocked(ai, aj + dj))) continue;
        const int next = nj * g.cols + ni;
        const double c = cost[at] + (di != 0 && dj != 0 ? std::sqrt(2.0) : 1.0);
        if (c < cost[next]) {
          cost[next] = c;
          parent[next] = at;
          open.push({c + h(ni, nj), next});
        }
      }
    }
  }
  if (!closed[target]) return std::nullopt;
  std::vector<int> cells;
  for (int at = target; at != -1; at = parent[at]) cells.push_back(at);
  std::reverse(cells.begin(), cells.end());
  // String pulling: keep a cell only when the one after it is not visible from the last kept.
  std::vector<int> kept{cells.front()};
  for (std::size_t k = 1; k + 1 < cells.size(); ++k) {
    const int a = kept.back(), b = cells[k + 1];
    if (!LineOfSight(g, a % g.cols, a / g.cols, b % g.cols, b / g.cols)) kept.push_back(cells[k]);
  }
  if (cells.size() > 1) kept.push_back(cells.back());
  AStarPath path;
  path.points_m.push_back(start_m);
  for (std::size_t k = 1; k + 1 < kept.size(); ++k) path.points_m.push_back(g.Center(kept[k] % g.cols, kept[k] / g.cols));
  path.points_m.push_back(goal_m);
  for (std::size_t k = 1; k < path.points_m.size(); ++k) path.length_m += (path.points_m[k] - path.points_m[k - 1]).norm();
  return path;
}

std::vector<ForbiddenDisc> TrueHazards(const SimWorld& world, double half_width_m, double min_height_m) {
  std::vector<ForbiddenDisc> discs;
  for (const RockModel& rock : world.rocks()) {
    const double ground = world.GroundHeight(rock.center_m.x(), rock.center_m.y());
    if (rock.top_z_m() - ground <= min_height_m) continue;
    discs.push_back({rock.center_m.head<2>(), rock.footprint_radius_m() + half_width_m});
  }
  for (const auto& pit : world.spec().pits()) {
    discs.push_back({{pit.x_m(), pit.y_m()}, pit.radius_m() + half_width_m});
  }
  return discs;
}

}  // namespace rover
