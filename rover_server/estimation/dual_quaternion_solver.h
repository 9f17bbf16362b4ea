#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rover {

// The rigid motion minimising sum_i w_i |target_i - (R source_i + T)|^2, in closed form with dual
// quaternions (Walker, Shao and Volz 1991), as the thesis's registration solves each iteration
// (3.3.1). Rotation and translation come out together: the rotation quaternion is the eigenvector
// of a 4x4 symmetric matrix for its largest eigenvalue, the translation follows from it.
struct RigidMotion {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d T = Eigen::Vector3d::Zero();
  Eigen::Isometry3d Isometry() const;
};

// Needs at least 3 pairs that are not collinear and a positive total weight; otherwise returns
// false and leaves `motion` alone. `weights` may be empty (every pair weighs 1).
bool SolveRigidMotionDualQuaternion(const std::vector<Eigen::Vector3d>& source,
                                    const std::vector<Eigen::Vector3d>& target,
                                    const std::vector<double>& weights, RigidMotion* motion);

// Accumulates the sums the solution needs pair by pair, so the registration's loop solves without
// copying its pairs out.
class DualQuaternionAccumulator {
 public:
  void Add(const Eigen::Vector3d& source, const Eigen::Vector3d& target, double weight = 1.0);
  int pairs() const { return pairs_; }
  bool Solve(RigidMotion* motion) const;

 private:
  Eigen::Matrix4d c1_ = Eigen::Matrix4d::Zero();  // -2 sum w Q(y)^T W(x)
  Eigen::Matrix4d c3_ = Eigen::Matrix4d::Zero();  //  2 sum w (W(x) - Q(y))
  Eigen::Vector3d weighted_source_ = Eigen::Vector3d::Zero();  // sum w x
  Eigen::Vector3d weighted_target_ = Eigen::Vector3d::Zero();  // sum w y
  double weight_sum_ = 0.0;
  int pairs_ = 0;
};

}  // namespace rover
