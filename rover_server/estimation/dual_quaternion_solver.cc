#include "rover_server/estimation/dual_quaternion_solver.h"

#include <cmath>

#include <Eigen/Eigenvalues>

namespace rover {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d k;
  k << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return k;
}

// Walker's Q(r) and W(r) for r = [v; s]: the matrices of left and right quaternion multiplication,
// r * p = Q(r) p and p * r = W(r) p.
Eigen::Matrix4d QMatrix(const Eigen::Vector3d& v, double s) {
  Eigen::Matrix4d q;
  q.topLeftCorner<3, 3>() = s * Eigen::Matrix3d::Identity() + Skew(v);
  q.topRightCorner<3, 1>() = v;
  q.bottomLeftCorner<1, 3>() = -v.transpose();
  q(3, 3) = s;
  return q;
}

Eigen::Matrix4d WMatrix(const Eigen::Vector3d& v, double s) {
  Eigen::Matrix4d w;
  w.topLeftCorner<3, 3>() = s * Eigen::Matrix3d::Identity() - Skew(v);
  w.topRightCorner<3, 1>() = v;
  w.bottomLeftCorner<1, 3>() = -v.transpose();
  w(3, 3) = s;
  return w;
}

}  // namespace

Eigen::Isometry3d RigidMotion::Isometry() const {
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = R;
  iso.translation() = T;
  return iso;
}

void DualQuaternionAccumulator::Add(const Eigen::Vector3d& source, const Eigen::Vector3d& target, double weight) {
  // Points enter as pure quaternions [p / 2; 0] (Walker et al., eq. 37), which makes the dual
  // part of the solution carry the translation directly.
  const Eigen::Vector3d x = 0.5 * source, y = 0.5 * target;
  c1_.noalias() += (-2.0 * weight) * QMatrix(y, 0.0).transpose() * WMatrix(x, 0.0);
  c3_.noalias() += (2.0 * weight) * (WMatrix(x, 0.0) - QMatrix(y, 0.0));
  weighted_source_ += weight * source;
  weighted_target_ += weight * target;
  weight_sum_ += weight;
  ++pairs_;
}

bool DualQuaternionAccumulator::Solve(RigidMotion* motion) const {
  if (pairs_ < 3 || !(weight_sum_ > 0.0)) return false;
  // With C2 = W I: A = 1/2 (C3^T C3 / (2W) - C1 - C1^T); r maximises r^T A r on the unit sphere.
  const Eigen::Matrix4d a = 0.5 * (c3_.transpose() * c3_ / (2.0 * weight_sum_) - c1_ - c1_.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eigen(a);
  if (eigen.info() != Eigen::Success) return false;
  const Eigen::Vector4d values = eigen.eigenvalues();  // ascending
  // Collinear or coincident points leave the rotation about their line free: the two largest
  // eigenvalues coincide.
  const double spread = values(3) - values(0);
  if (!(spread > 0.0) || (values(3) - values(2)) < 1e-9 * spread) return false;
  const Eigen::Vector4d r = eigen.eigenvectors().col(3);
  const Eigen::Vector3d rv = r.head<3>();
  const double r4 = r(3);
  // R = W(r)^T Q(r), upper-left block. The dual part s = -C3 r / 2W gives the translation; in the
  // frame it is the weighted centroids' offset once rotated, T = (sum w y - R sum w x) / W, which
  // is the form used here.
  const Eigen::Matrix3d rotation = (WMatrix(rv, r4).transpose() * QMatrix(rv, r4)).topLeftCorner<3, 3>();
  const Eigen::Vector3d translation = (weighted_target_ - rotation * weighted_source_) / weight_sum_;
  if (!rotation.allFinite() || !translation.allFinite()) return false;
  motion->R = rotation;
  motion->T = translation;
  return true;
}

bool SolveRigidMotionDualQuaternion(const std::vector<Eigen::Vector3d>& source,
                                    const std::vector<Eigen::Vector3d>& target,
                                    const std::vector<double>& weights, RigidMotion* motion) {
  if (source.size() != target.size() || (!weights.empty() && weights.size() != source.size())) return false;
  DualQuaternionAccumulator sums;
  for (std::size_t i = 0; i < source.size(); ++i) sums.Add(source[i], target[i], weights.empty() ? 1.0 : weights[i]);
  return sums.Solve(motion);
}

}  // namespace rover
