#include "rover_server/estimation/pose_ekf.h"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace rover {
namespace {

Eigen::Matrix3d PlanarRotation(double yaw_rad) {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  Eigen::Matrix3d r;
  r << c, -s, 0, s, c, 0, 0, 0, 1;
  return r;
}

// Jacobian of x + d (along the heading) with respect to x: eq. 3.10's F integrated over one step.
Eigen::Matrix3d ForwardJacobian(double yaw_rad, double distance_m) {
  Eigen::Matrix3d f = Eigen::Matrix3d::Identity();
  f(0, 2) = -distance_m * std::sin(yaw_rad);
  f(1, 2) = distance_m * std::cos(yaw_rad);
  return f;
}

double Square(double v) { return v * v; }

// A measurement of the state itself (H = I) with innovation y and noise R against a prior
// covariance: the chi-square of y, and when it passes the gate, the gain (eq. 3.18) and the
// updated covariance in Joseph form (3.19), which stays symmetric and positive definite.
struct IdentityUpdate {
  bool passed = false;
  double chi2 = 0.0;
  Eigen::Matrix3d gain = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

IdentityUpdate UpdateWithIdentity(const Eigen::Matrix3d& prior, const Eigen::Matrix3d& R, const Eigen::Vector3d& y,
                                  double chi2_gate) {
  IdentityUpdate u;
  const Eigen::Matrix3d S_inv = (prior + R).inverse();
  u.chi2 = y.dot(S_inv * y);
  if (!std::isfinite(u.chi2) || u.chi2 > chi2_gate) return u;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  u.gain = prior * S_inv;
  u.covariance = Symmetrized((I - u.gain) * prior * (I - u.gain).transpose() + u.gain * R * u.gain.transpose());
  u.passed = true;
  return u;
}

}  // namespace

Eigen::Matrix3d Symmetrized(const Eigen::Matrix3d& m) { return 0.5 * (m + m.transpose()); }

PoseEkf::PoseEkf(const proto::EkfOptions& options, const Pose2& start) : options_(options) {
  x_ << start.x_m, start.y_m, start.yaw_rad;
  P_ = Eigen::Vector3d(Square(options.initial_sigma_m()), Square(options.initial_sigma_m()),
                       Square(options.initial_sigma_rad()))
           .asDiagonal();
  anchor_ = start;
  anchor_P_ = P_;
  q_since_anchor_.setZero();
  increment_cov_.setZero();
}

Eigen::Vector3d PoseEkf::PredictedIncrement() const {
  const Pose2 delta = anchor_.Inverse().Compose(pose());
  return {delta.x_m, delta.y_m, delta.yaw_rad};
}

void PoseEkf::AddProcessNoise(const Eigen::Matrix3d& q_body) {
  const Eigen::Matrix3d to_world = PlanarRotation(x_(2));
  const Eigen::Matrix3d q_world = to_world * q_body * to_world.transpose();
  P_ = Symmetrized(P_ + q_world);
  q_since_anchor_ += q_world;
  const Eigen::Matrix3d to_anchor = PlanarRotation(x_(2) - anchor_.yaw_rad);
  increment_cov_ = Symmetrized(increment_cov_ + to_anchor * q_body * to_anchor.transpose());
}

void PoseEkf::PredictForward(double distance_m) {
  if (!std::isfinite(distance_m)) return;
  const double d = std::abs(distance_m);
  const Eigen::Matrix3d f = ForwardJacobian(x_(2), distance_m);
  P_ = Symmetrized(f * P_ * f.transpose());
  // The increment's covariance moves the same way, with the heading relative to the anchor.
  const Eigen::Matrix3d f_inc = ForwardJacobian(x_(2) - anchor_.yaw_rad, distance_m);
  increment_cov_ = Symmetrized(f_inc * increment_cov_ * f_inc.transpose());
  x_(0) += distance_m * std::cos(x_(2));
  x_(1) += distance_m * std::sin(x_(2));
  const Eigen::Vector3d sigma(options_.sigma_along_per_m() * d + options_.sigma_floor_m(),
                              options_.sigma_across_per_m() * d + options_.sigma_floor_m(),
                              options_.sigma_heading_rad_per_m() * d + options_.sigma_floor_rad());
  AddProcessNoise(sigma.cwiseProduct(sigma).asDiagonal());
}

void PoseEkf::PredictTurn(double angle_rad) {
  if (!std::isfinite(angle_rad)) return;
  x_(2) = WrapAngleRad(x_(2) + angle_rad);
  const Eigen::Vector3d sigma(options_.sigma_floor_m(), options_.sigma_floor_m(),
                              options_.sigma_turn_rad_per_rad() * std::abs(angle_rad) + options_.sigma_floor_rad());
  AddProcessNoise(sigma.cwiseProduct(sigma).asDiagonal());
}

void PoseEkf::Rebase() {
  anchor_ = pose();
  anchor_P_ = P_;
  q_since_anchor_.setZero();
  increment_cov_.setZero();
}

PoseEkf::UpdateOutcome PoseEkf::UpdateVision(const Eigen::Vector3d& motion, const Eigen::Matrix3d& motion_covariance) {
  UpdateOutcome outcome;
  if (!motion.allFinite() || !motion_covariance.allFinite()) {
    Rebase();
    return outcome;
  }
  if (options_.measurement() == proto::VISION_RELATIVE_COVARIANCE) {
    const Eigen::Vector3d predicted = PredictedIncrement();
    Eigen::Vector3d y = motion - predicted;
    y(2) = WrapAngleRad(y(2));
    const IdentityUpdate u = UpdateWithIdentity(increment_cov_, Symmetrized(motion_covariance), y, options_.chi2_gate());
    outcome.innovation = y;
    outcome.chi2 = u.chi2;
    if (!u.passed) {
      Rebase();
      return outcome;
    }
    Eigen::Vector3d fused = predicted + u.gain * y;
    fused(2) = WrapAngleRad(fused(2));
    const Pose2 next = anchor_.Compose({fused(0), fused(1), fused(2)});
    const double c = std::cos(anchor_.yaw_rad), s = std::sin(anchor_.yaw_rad);
    Eigen::Matrix3d j_anchor = Eigen::Matrix3d::Identity();
    j_anchor(0, 2) = -s * fused(0) - c * fused(1);
    j_anchor(1, 2) = c * fused(0) - s * fused(1);
    const Eigen::Matrix3d j_increment = PlanarRotation(anchor_.yaw_rad);
    x_ << next.x_m, next.y_m, next.yaw_rad;
    P_ = Symmetrized(j_anchor * anchor_P_ * j_anchor.transpose() + j_increment * u.covariance * j_increment.transpose());
  } else {
    // Eq. 3.16: z = x(previous update) + the registered motion, carried into the world frame.
    const Pose2 z_pose = anchor_.Compose({motion(0), motion(1), motion(2)});
    Eigen::Vector3d y(z_pose.x_m - x_(0), z_pose.y_m - x_(1), WrapAngleRad(z_pose.yaw_rad - x_(2)));
    // 3.3.4: R = G^2 Q, Q being what the motions since the previous update added (its diagonal,
    // as the thesis takes both diagonal), with a floor so a look without motion still weighs.
    const Eigen::Vector3d gains(options_.gain_x(), options_.gain_y(), options_.gain_phi());
    Eigen::Vector3d q = q_since_anchor_.diagonal();
    q(0) = std::max(q(0), Square(options_.sigma_floor_m()));
    q(1) = std::max(q(1), Square(options_.sigma_floor_m()));
    q(2) = std::max(q(2), Square(options_.sigma_floor_rad()));
    const Eigen::Matrix3d R = gains.cwiseProduct(gains).cwiseProduct(q).asDiagonal();
    const IdentityUpdate u = UpdateWithIdentity(P_, R, y, options_.chi2_gate());
    outcome.innovation = y;
    outcome.chi2 = u.chi2;
    if (!u.passed) {
      Rebase();
      return outcome;
    }
    x_ += u.gain * y;  // eq. 3.17
    x_(2) = WrapAngleRad(x_(2));
    P_ = u.covariance;
  }
  outcome.accepted = true;
  Rebase();
  return outcome;
}

}  // namespace rover
