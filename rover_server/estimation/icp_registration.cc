#include "rover_server/estimation/icp_registration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <nanoflann.hpp>

#include "common/geometry/pose2.h"

namespace rover {
namespace {

struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>* points;
  std::size_t kdtree_get_point_count() const { return points->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*points)[i][static_cast<int>(dim)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const { return false; }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3,
                                                   std::uint32_t>;

std::string Millimetres(double metres) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f mm", 1000.0 * metres);
  return text;
}

bool Finite(const Eigen::Vector3f& p) { return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()); }

double RotationAngleDeg(const Eigen::Matrix3d& r) {
  const double c = std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0);
  return RadToDeg(std::acos(c));
}

// A pair of the current iteration: the source point's index, its target point, their distance.
struct Pair {
  std::uint32_t source = 0;
  std::uint32_t target = 0;
  double distance_m = 0.0;
};

}  // namespace

struct IcpRegistration::Index {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> sigma_m;
  CloudAdaptor adaptor{&points};
  std::unique_ptr<KdTree> tree;

  int normal_neighbours = 8;
  // Surface normals, fitted when a point is first paired (most target points never are).
  mutable std::vector<Eigen::Vector3f> normals;
  mutable std::vector<std::uint8_t> normal_state;  // 0 not fitted, 1 fitted, 2 no fit

  // The closest target point to `p`, and the squared distance.
  bool Closest(const Eigen::Vector3f& p, std::uint32_t* index, float* distance_sq) const {
    if (!tree) return false;
    nanoflann::KNNResultSet<float, std::uint32_t> result(1);
    result.init(index, distance_sq);
    tree->findNeighbors(result, p.data(), nanoflann::SearchParams(10));
    return result.size() == 1;
  }

  // The unit normal of the plane through point i's neighbours (their scatter's weakest
  // direction), or nullptr when too few neighbours lie close by.
  const Eigen::Vector3f* Normal(std::uint32_t i) const {
    if (normal_state.empty()) {
      normals.assign(points.size(), Eigen::Vector3f::Zero());
      normal_state.assign(points.size(), 0);
    }
    if (normal_state[i] == 0) {
      constexpr int kMax = 32;
      const int k = std::clamp(normal_neighbours, 3, kMax);
      std::uint32_t idx[kMax];
      float d2[kMax];
      nanoflann::KNNResultSet<float, std::uint32_t> knn(k);
      knn.init(idx, d2);
      tree->findNeighbors(knn, points[i].data(), nanoflann::SearchParams(10));
      normal_state[i] = 2;
      if (knn.size() >= 3) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (std::size_t m = 0; m < knn.size(); ++m) mean += points[idx[m]].cast<double>();
        mean /= static_cast<double>(knn.size());
        Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
        for (std::size_t m = 0; m < knn.size(); ++m) {
          const Eigen::Vector3d d = points[idx[m]].cast<double>() - mean;
          scatter += d * d.transpose();
        }
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
        // A line of neighbours (two small eigenvalues) has no plane.
        if (eigen.eigenvalues()(1) > 1e-3 * eigen.eigenvalues()(2)) {
          normals[i] = eigen.eigenvectors().col(0).cast<float>();
          normal_state[i] = 1;
        }
      }
    }
    return normal_state[i] == 1 ? &normals[i] : nullptr;
  }
};

proto::RegistrationOptions DefaultRegistrationOptions() {
  proto::RegistrationOptions o;
  o.set_max_iterations(40);
  o.set_converged_translation_m(0.0005);
  o.set_converged_rotation_deg(0.01);
  o.set_resolution_m(0.0);           // measured on each target map
  o.set_xi_m(0.0);                   // from the histogram
  o.set_initial_max_distance_m(0.0); // 20 D (Zhang)
  o.set_min_pairs(30);
  o.set_max_residual_m(0.03);
  o.set_max_correction_m(0.25);
  o.set_max_correction_deg(15.0);
  o.set_weight_by_range_sigma(false);
  o.set_max_range_m(0.0);
  o.set_min_information(0.0);
  o.set_metric(proto::POINT_TO_POINT);
  o.set_normal_neighbours(8);
  return o;
}

IcpRegistration::IcpRegistration(const proto::RegistrationOptions& options, std::vector<Eigen::Vector3f> target,
                                 std::vector<float> range_sigma_m)
    : options_(options), index_(std::make_unique<Index>()) {
  const bool with_sigma = range_sigma_m.size() == target.size();
  for (std::size_t i = 0; i < target.size(); ++i) {
    if (!Finite(target[i])) continue;
    if (options_.max_range_m() > 0 && target[i].norm() > options_.max_range_m()) continue;
    index_->points.push_back(target[i]);
    index_->sigma_m.push_back(with_sigma ? range_sigma_m[i] : 0.f);
  }
  index_->normal_neighbours = static_cast<int>(options_.normal_neighbours() ? options_.normal_neighbours() : 8);
  if (!index_->points.empty()) {
    index_->tree = std::make_unique<KdTree>(3, index_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  }
}

IcpRegistration::~IcpRegistration() = default;

std::size_t IcpRegistration::target_size() const { return index_->points.size(); }

double IcpRegistration::MeasuredResolution() const {
  const std::size_t n = index_->points.size();
  if (n < 2) return 0.0;
  const std::size_t stride = std::max<std::size_t>(1, n / 512);
  double sum = 0.0;
  int count = 0;
  for (std::size_t i = 0; i < n; i += stride) {
    std::uint32_t idx[2];
    float d2[2];
    nanoflann::KNNResultSet<float, std::uint32_t> result(2);
    result.init(idx, d2);
    index_->tree->findNeighbors(result, index_->points[i].data(), nanoflann::SearchParams(10));
    if (result.size() < 2) continue;
    sum += std::sqrt(static_cast<double>(d2[1]));
    ++count;
  }
  return count > 0 ? sum / count : 0.0;
}

double HistogramValley(const std::vector<double>& distances_m, double max_m, int bins) {
  if (distances_m.empty() || !(max_m > 0.0) || bins < 3) return max_m;
  std::vector<int> histogram(bins, 0);
  for (double d : distances_m) {
    const int b = std::clamp(static_cast<int>(d / max_m * bins), 0, bins - 1);
    ++histogram[b];
  }
  int peak = 0;
  while (peak + 1 < bins && histogram[peak + 1] >= histogram[peak]) ++peak;
  for (int b = peak + 1; b + 1 < bins; ++b) {
    if (histogram[b] <= histogram[b + 1] && histogram[b] < histogram[peak]) return (b + 1) * max_m / bins;
  }
  return max_m;
}

double AdaptiveMaxDistance(double mu, double sigma, double resolution_m, double xi_m) {
  if (mu < resolution_m) return mu + 3.0 * sigma;       // registration is quite good
  if (mu < 3.0 * resolution_m) return mu + 2.0 * sigma; // still good
  if (mu < 6.0 * resolution_m) return mu + sigma;       // not too bad
  return xi_m;                                          // bad: fall back on the histogram
}

Eigen::Vector3d PlanarMotion(const RigidMotion& motion) {
  const Eigen::Vector3d x_axis = motion.R.col(0);
  return {motion.T.x(), motion.T.y(), std::atan2(x_axis.y(), x_axis.x())};
}

RegistrationResult IcpRegistration::Register(const std::vector<Eigen::Vector3f>& source_in,
                                             const Eigen::Isometry3d& initial,
                                             const std::vector<float>& source_range_sigma_m) const {
  const auto start = std::chrono::steady_clock::now();
  RegistrationResult result;
  result.motion.R = initial.linear();
  result.motion.T = initial.translation();
  auto finish = [&](const std::string& refusal) {
    result.accepted = refusal.empty();
    result.refusal = refusal;
    result.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return result;
  };
  auto underdetermined = [&](const std::string& refusal) {
    result.underdetermined = true;
    return finish(refusal);
  };

  const bool with_sigma = source_range_sigma_m.size() == source_in.size();
  std::vector<Eigen::Vector3f> source;
  std::vector<float> source_sigma;
  source.reserve(source_in.size());
  for (std::size_t i = 0; i < source_in.size(); ++i) {
    if (!Finite(source_in[i])) continue;
    if (options_.max_range_m() > 0 && source_in[i].norm() > options_.max_range_m()) continue;
    source.push_back(source_in[i]);
    source_sigma.push_back(with_sigma ? source_range_sigma_m[i] : 0.f);
  }
  if (!initial.matrix().allFinite()) return finish("the initial guess is not a number");
  const std::size_t min_pairs = std::max<std::size_t>(3, options_.min_pairs());
  if (source.size() < min_pairs || index_->points.size() < min_pairs) {
    return underdetermined("too few points to register (" + std::to_string(source.size()) + " and " +
                  std::to_string(index_->points.size()) + ", need " + std::to_string(min_pairs) + ")");
  }

  const double resolution = options_.resolution_m() > 0 ? options_.resolution_m() : MeasuredResolution();
  result.resolution_m = resolution;
  double max_distance = options_.initial_max_distance_m() > 0 ? options_.initial_max_distance_m() : 20.0 * resolution;
  const bool weighted = options_.weight_by_range_sigma();
  const bool point_to_plane = options_.metric() == proto::POINT_TO_PLANE;

  Eigen::Isometry3d current = initial;
  std::vector<Pair> pairs;
  std::vector<double> distances;
  pairs.reserve(source.size());
  distances.reserve(source.size());
  auto match = [&](double threshold) {
    pairs.clear();
    const Eigen::Isometry3f current_f = current.cast<float>();
    const float threshold_sq = static_cast<float>(threshold * threshold);
    for (std::uint32_t i = 0; i < source.size(); ++i) {
      const Eigen::Vector3f p = current_f * source[i];
      std::uint32_t j;
      float d2;
      if (!index_->Closest(p, &j, &d2) || !(d2 < threshold_sq)) continue;
      pairs.push_back({i, j, std::sqrt(static_cast<double>(d2))});
    }
  };

  for (int iteration = 1; iteration <= static_cast<int>(std::max(1u, options_.max_iterations())); ++iteration) {
    result.iterations = iteration;
    match(max_distance);
    if (pairs.size() < min_pairs) {
      result.pairs = static_cast<int>(pairs.size());
      return finish("too few pairs within " + Millimetres(max_distance) + " (" + std::to_string(pairs.size()) + ")");
    }
    double mu = 0.0;
    for (const Pair& p : pairs) mu += p.distance_m;
    mu /= pairs.size();
    double var = 0.0;
    distances.clear();
    for (const Pair& p : pairs) {
      var += (p.distance_m - mu) * (p.distance_m - mu);
      distances.push_back(p.distance_m);
    }
    const double sigma = std::sqrt(var / pairs.size());
    const double xi = options_.xi_m() > 0 ? options_.xi_m() : HistogramValley(distances, max_distance);
    max_distance = std::max(AdaptiveMaxDistance(mu, sigma, resolution, xi), 1e-6);
    result.max_distance_m = max_distance;

    auto weight = [&](const Pair& p) {
      if (!weighted) return 1.0;
      const double s2 = static_cast<double>(source_sigma[p.source]) * source_sigma[p.source] +
                        static_cast<double>(index_->sigma_m[p.target]) * index_->sigma_m[p.target];
      return 1.0 / (s2 + resolution * resolution);
    };
    RigidMotion step;
    int used = 0;
    bool solved = false;
    if (point_to_plane) {
      Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      for (const Pair& p : pairs) {
        if (p.distance_m >= max_distance) continue;
        const Eigen::Vector3f* n = index_->Normal(p.target);
        if (!n) continue;
        const Eigen::Vector3d nd = n->cast<double>();
        const Eigen::Vector3d x = current * source[p.source].cast<double>();
        const double r = nd.dot(x - index_->points[p.target].cast<double>());
        Eigen::Matrix<double, 6, 1> j;
        j.head<3>() = nd;
        j.tail<3>() = x.cross(nd);
        const double w = weight(p);
        h.noalias() += w * j * j.transpose();
        g.noalias() += w * r * j;
        ++used;
      }
      if (static_cast<std::size_t>(used) >= min_pairs) {
        // A little damping keeps directions the surfaces leave free (a plain's slide) still.
        h.diagonal().array() += 1e-6 * std::max(1.0, h.trace());
        const Eigen::Matrix<double, 6, 1> delta = -h.ldlt().solve(g);
        if (delta.allFinite()) {
          const Eigen::Vector3d omega = delta.tail<3>();
          step.R = omega.norm() > 0 ? Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix()
                                    : Eigen::Matrix3d::Identity();
          step.T = delta.head<3>();
          solved = true;
        }
      }
    } else {
      DualQuaternionAccumulator sums;
      for (const Pair& p : pairs) {
        if (p.distance_m >= max_distance) continue;
        sums.Add(current * source[p.source].cast<double>(), index_->points[p.target].cast<double>(), weight(p));
      }
      used = sums.pairs();
      solved = static_cast<std::size_t>(used) >= min_pairs && sums.Solve(&step);
    }
    if (!solved) {
      result.pairs = used;
      return underdetermined("the pairs do not determine a motion (" + std::to_string(used) + " pairs)");
    }
    current = step.Isometry() * current;
    if (step.T.norm() < options_.converged_translation_m() &&
        RotationAngleDeg(step.R) < options_.converged_rotation_deg()) {
      result.converged = true;
      break;
    }
  }

  // The final pairs, at the final motion and threshold: residual and information.
  match(max_distance);
  result.motion.R = current.linear();
  result.motion.T = current.translation();
  result.pairs = static_cast<int>(pairs.size());
  if (pairs.size() < min_pairs) return finish("too few pairs at the solution (" + std::to_string(pairs.size()) + ")");
  double sum_sq = 0.0;
  int residual_pairs = 0;
  for (const Pair& p : pairs) {
    double d = p.distance_m;
    if (point_to_plane) {
      const Eigen::Vector3f* n = index_->Normal(p.target);
      if (!n) continue;
      d = n->cast<double>().dot(current * source[p.source].cast<double>() - index_->points[p.target].cast<double>());
    }
    sum_sq += d * d;
    ++residual_pairs;
  }
  result.residual_m = residual_pairs ? std::sqrt(sum_sq / residual_pairs) : 0.0;

  // Point-to-plane information of (tx, ty, tz, rx, ry, rz) from normals at up to 400 target points:
  // a plain's normals all point up and leave x, y and yaw free.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  const std::size_t stride = std::max<std::size_t>(1, pairs.size() / 400);
  int used = 0;
  for (std::size_t k = 0; k < pairs.size(); k += stride) {
    const Eigen::Vector3f* normal = index_->Normal(pairs[k].target);
    if (!normal) continue;
    const Eigen::Vector3d n = normal->cast<double>();
    const Eigen::Vector3d p = current * source[pairs[k].source].cast<double>();
    Eigen::Matrix<double, 1, 6> j;
    j.head<3>() = n.transpose();
    j.tail<3>() = p.cross(n).transpose();
    information += j.transpose() * j;
    ++used;
  }
  if (used > 0) {
    const int planar[3] = {0, 1, 5};
    Eigen::Matrix3d planar_information;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) planar_information(r, c) = information(planar[r], planar[c]);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(planar_information / used);
    result.min_information = eigen.eigenvalues()(0);
    const Eigen::Matrix<double, 6, 6> regularised =
        information + 1e-9 * Eigen::Matrix<double, 6, 6>::Identity() * std::max(1.0, information.trace());
    const Eigen::Matrix<double, 6, 6> covariance =
        regularised.inverse() * std::max(result.residual_m * result.residual_m, resolution * resolution * 0.01) *
        (static_cast<double>(pairs.size()) / used);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) result.planar_covariance(r, c) = covariance(planar[r], planar[c]);
  }

  if (!result.motion.R.allFinite() || !result.motion.T.allFinite()) return finish("the solution is not a number");
  if (result.residual_m > options_.max_residual_m()) {
    return finish("residual " + Millimetres(result.residual_m) + " above " + Millimetres(options_.max_residual_m()));
  }
  const Eigen::Isometry3d correction = current * initial.inverse();
  if (correction.translation().norm() > options_.max_correction_m() ||
      RotationAngleDeg(correction.linear()) > options_.max_correction_deg()) {
    char moved[96];
    std::snprintf(moved, sizeof(moved), "%.3f m and %.1f deg", correction.translation().norm(),
                  RotationAngleDeg(correction.linear()));
    result.correction_too_large = true;
    return finish(std::string("the solution moved the guess by ") + moved + ", beyond the limits");
  }
  if (result.min_information < options_.min_information()) {
    return underdetermined("the maps constrain the motion in too few directions (information " +
                  std::to_string(result.min_information) + ", need " + std::to_string(options_.min_information()) + ")");
  }
  return finish("");
}

}  // namespace rover
