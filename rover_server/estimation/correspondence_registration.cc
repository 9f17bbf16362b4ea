#include "rover_server/estimation/correspondence_registration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <string>

#include <Eigen/LU>

namespace rover {

RegistrationResult RegisterCorrespondences(const std::vector<Eigen::Vector3f>& source,
                                           const std::vector<Eigen::Vector3f>& target,
                                           const proto::CorrespondenceOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  RegistrationResult result;
  auto finish = [&](const std::string& refusal) {
    result.accepted = refusal.empty();
    result.refusal = refusal;
    result.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return result;
  };
  std::vector<Eigen::Vector3d> a, b;
  for (std::size_t i = 0; i < source.size() && i < target.size(); ++i) {
    if (!source[i].allFinite() || !target[i].allFinite()) continue;
    a.push_back(source[i].cast<double>());
    b.push_back(target[i].cast<double>());
  }
  const std::size_t min_inliers = std::max<std::size_t>(3, options.min_inliers());
  if (a.size() < min_inliers) {
    return finish("too few tracked features (" + std::to_string(a.size()) + ", need " + std::to_string(min_inliers) + ")");
  }
  // Stereo range error grows with the square of the range: beyond 1 m a pair's tolerance and
  // weight follow it, scaled from inlier_distance_m.
  std::vector<double> tolerance_sq(a.size()), weight(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double r = std::max({a[i].norm(), b[i].norm(), 1.0});
    const double tolerance = options.inlier_distance_m() * r * r;
    tolerance_sq[i] = tolerance * tolerance;
    weight[i] = 1.0 / (r * r * r * r);
  }
  std::mt19937_64 rng(options.seed());
  std::uniform_int_distribution<std::size_t> pick(0, a.size() - 1);
  auto inliers_of = [&](const RigidMotion& m, std::vector<std::size_t>* inliers) {
    inliers->clear();
    for (std::size_t i = 0; i < a.size(); ++i) {
      if ((m.R * a[i] + m.T - b[i]).squaredNorm() < tolerance_sq[i]) inliers->push_back(i);
    }
  };
  std::vector<std::size_t> best, current;
  for (unsigned it = 0; it < std::max(1u, options.ransac_iterations()); ++it) {
    const std::size_t i = pick(rng), j = pick(rng), k = pick(rng);
    if (i == j || j == k || i == k) continue;
    RigidMotion m;
    if (!SolveRigidMotionDualQuaternion({a[i], a[j], a[k]}, {b[i], b[j], b[k]}, {}, &m)) continue;
    inliers_of(m, &current);
    if (current.size() > best.size()) best.swap(current);
  }
  // Refit on the consensus, then once more on the refit's own inliers.
  RigidMotion motion;
  for (int round = 0; round < 2; ++round) {
    if (best.size() < min_inliers) break;
    std::vector<Eigen::Vector3d> sa, sb;
    std::vector<double> sw;
    for (std::size_t i : best) {
      sa.push_back(a[i]);
      sb.push_back(b[i]);
      sw.push_back(weight[i]);
    }
    if (!SolveRigidMotionDualQuaternion(sa, sb, sw, &motion)) return finish("the consensus does not determine a motion");
    inliers_of(motion, &best);
  }
  result.iterations = static_cast<int>(options.ransac_iterations());
  result.pairs = static_cast<int>(best.size());
  if (best.size() < min_inliers || best.size() < options.min_inlier_fraction() * a.size()) {
    return finish("only " + std::to_string(best.size()) + " of " + std::to_string(a.size()) +
                  " tracked features agree on one motion");
  }
  result.motion = motion;
  result.converged = true;
  double sum_sq = 0.0, weighted_sq = 0.0;
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  for (std::size_t i : best) {
    const Eigen::Vector3d p = motion.R * a[i] + motion.T;
    sum_sq += (p - b[i]).squaredNorm();
    weighted_sq += weight[i] * (p - b[i]).squaredNorm();
    // d(R a + T) / d(t, omega) = [I, -[p]x]
    Eigen::Matrix<double, 3, 6> j;
    j.leftCols<3>() = Eigen::Matrix3d::Identity();
    j.rightCols<3>() << 0, p.z(), -p.y(), -p.z(), 0, p.x(), p.y(), -p.x(), 0;
    information += weight[i] * j.transpose() * j;
  }
  result.residual_m = std::sqrt(sum_sq / best.size());
  const double sigma_sq = std::max(weighted_sq / (3.0 * best.size()), 1e-8);
  const Eigen::Matrix<double, 6, 6> covariance = sigma_sq * information.inverse();
  const int planar[3] = {0, 1, 5};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) result.planar_covariance(r, c) = covariance(planar[r], planar[c]);
  result.min_information = 1.0;
  if (!result.planar_covariance.allFinite()) return finish("the inliers do not determine a motion");
  return finish("");
}

}  // namespace rover
