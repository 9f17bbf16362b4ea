#include "tests/planning/kinematic_toy.h"

#include <cmath>
#include <queue>

namespace rover::toy {
namespace {

// Whether the disc of `radius` at p touches any obstacle.
bool Hits(const std::vector<Obstacle>& obstacles, const Eigen::Vector2d& p, double radius) {
  for (const Obstacle& o : obstacles) {
    if (o.SignedDistance(p) < radius) return true;
  }
  return false;
}

// 4-connected search on 5 cm cells of the free configuration space.
bool Connected(const Field& f, double radius) {
  const double cell = 0.05;
  const int nx = static_cast<int>((f.yard.max_x_m - f.yard.min_x_m) / cell);
  const int ny = static_cast<int>((f.yard.max_y_m - f.yard.min_y_m) / cell);
  auto center = [&](int i, int j) {
    return Eigen::Vector2d(f.yard.min_x_m + (i + 0.5) * cell, f.yard.min_y_m + (j + 0.5) * cell);
  };
  auto free = [&](int i, int j) {
    const Eigen::Vector2d p = center(i, j);
    return f.yard.Contains(p, radius) && !Hits(f.obstacles, p, radius);
  };
  const int si = static_cast<int>((f.start.x_m - f.yard.min_x_m) / cell), sj = static_cast<int>((f.start.y_m - f.yard.min_y_m) / cell);
  const int gi = static_cast<int>((f.goal.x() - f.yard.min_x_m) / cell), gj = static_cast<int>((f.goal.y() - f.yard.min_y_m) / cell);
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(nx) * ny, 0);
  std::queue<std::pair<int, int>> q;
  q.push({si, sj});
  seen[static_cast<std::size_t>(sj) * nx + si] = 1;
  while (!q.empty()) {
    const auto [i, j] = q.front();
    q.pop();
    if (std::abs(i - gi) <= 1 && std::abs(j - gj) <= 1) return true;
    const int di[] = {1, -1, 0, 0}, dj[] = {0, 0, 1, -1};
    for (int k = 0; k < 4; ++k) {
      const int ii = i + di[k], jj = j + dj[k];
      if (ii < 0 || jj < 0 || ii >= nx || jj >= ny) continue;
      auto& s = seen[static_cast<std::size_t>(jj) * nx + ii];
      if (s || !free(ii, jj)) continue;
      s = 1;
      q.push({ii, jj});
    }
  }
  return false;
}

Obstacle RandomRock(std::mt19937& rng, const Eigen::Vector2d& c) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (u(rng) < 0.5) return Obstacle::Circle(c, 0.10 + 0.25 * u(rng));
  const double a = 0.15 + 0.30 * u(rng);
  return Obstacle::Ellipse(c, a, std::max(0.06, a * (0.25 + 0.6 * u(rng))), 2 * kPi * u(rng));
}

}  // namespace

Field RandomField(std::uint64_t seed, double rover_radius_m, double clearance_m) {
  std::mt19937 rng(static_cast<std::uint32_t>(seed * 2654435761u + 17));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double reach = rover_radius_m + clearance_m;
  for (;;) {
    Field f;
    const double m = 0.6;
    f.start.x_m = m + (6.0 - 2 * m) * u(rng);
    f.start.y_m = m + (6.0 - 2 * m) * u(rng);
    f.start.yaw_rad = WrapAngleRad(2 * kPi * u(rng));
    f.goal = {m + (6.0 - 2 * m) * u(rng), m + (6.0 - 2 * m) * u(rng)};
    const Eigen::Vector2d s(f.start.x_m, f.start.y_m);
    if ((f.goal - s).norm() < 3.0) continue;
    // A rock across the line, sometimes with a second overlapping it (a wall of two).
    const Eigen::Vector2d dir = (f.goal - s).normalized(), side(-dir.y(), dir.x());
    const Eigen::Vector2d on_line = s + (0.35 + 0.3 * u(rng)) * (f.goal - s) + 0.15 * (u(rng) - 0.5) * side;
    f.obstacles.push_back(RandomRock(rng, on_line));
    if (u(rng) < 0.4) {
      const double off = (u(rng) < 0.5 ? 1 : -1) * (0.2 + 0.25 * u(rng));
      f.obstacles.push_back(RandomRock(rng, on_line + off * side));
    }
    const int extra = 2 + static_cast<int>(6 * u(rng));
    for (int k = 0; k < extra; ++k) f.obstacles.push_back(RandomRock(rng, {6.0 * u(rng), 6.0 * u(rng)}));
    for (std::size_t k = 0; k < f.obstacles.size(); ++k) f.obstacles[k].id = static_cast<std::uint32_t>(k + 1);
    if (Hits(f.obstacles, s, reach + 0.05) || Hits(f.obstacles, f.goal, reach + 0.05)) continue;
    if (!Connected(f, reach)) continue;
    return f;
  }
}

RunResult Run(const Field& field, FlowNavigator& navigator, double rover_radius_m, int max_decisions, double slip,
              std::uint64_t slip_seed) {
  navigator.ResetHistory();
  navigator.SetYard(field.yard);
  navigator.SetObstacles(field.obstacles);
  navigator.SetGoal(field.goal);
  std::mt19937 rng(static_cast<std::uint32_t>(slip_seed));
  std::normal_distribution<double> noise(0.0, 1.0);
  RunResult r;
  Pose2 pose = field.start;
  r.track.push_back(pose);
  const Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity() * 1e-4;
  for (; r.decisions < max_decisions; ++r.decisions) {
    const StepDecision d = navigator.Decide(pose, covariance);
    if (d.action == StepDecision::Action::kArrived) {
      r.arrived = (Eigen::Vector2d(pose.x_m, pose.y_m) - field.goal).norm() <= navigator.tolerance_m();
      if (!r.arrived) r.failure = "arrived short";
      return r;
    }
    if (d.action == StepDecision::Action::kStop) {
      r.failure = "stop: " + d.why;
      return r;
    }
    if (d.action == StepDecision::Action::kTurn) {
      pose.yaw_rad = WrapAngleRad(pose.yaw_rad + d.turn_rad * (1.0 + slip * noise(rng)));
    } else {
      const double length = d.distance_m * (1.0 + slip * noise(rng));
      const Eigen::Vector2d from(pose.x_m, pose.y_m);
      const Eigen::Vector2d to = from + length * Eigen::Vector2d(std::cos(pose.yaw_rad), std::sin(pose.yaw_rad));
      bool hit = false;
      for (int k = 1; k <= 20 && !hit; ++k) hit = Hits(field.obstacles, from + (to - from) * (k / 20.0), rover_radius_m);
      if (hit) ++r.intrusions;
      pose.x_m = to.x();
      pose.y_m = to.y();
      r.path_m += length;
    }
    r.track.push_back(pose);
  }
  r.failure = "no arrival within the decision budget";
  return r;
}

}  // namespace rover::toy
