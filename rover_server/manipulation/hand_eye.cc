#include "rover_server/manipulation/hand_eye.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace rover {

StatusOr<HandEyeFit> FitHandEye(const std::vector<Eigen::Vector3d>& p_arm0, const std::vector<Eigen::Vector3d>& p_cam) {
  if (p_arm0.size() != p_cam.size()) return Status::Error("hand-eye: the two point lists differ in length");
  const int n = static_cast<int>(p_arm0.size());
  if (n < 4) return Status::Error("hand-eye: need at least 4 point pairs, got " + std::to_string(n));
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (int i = 0; i < n; ++i) {
    if (!p_arm0[i].allFinite() || !p_cam[i].allFinite()) return Status::Error("hand-eye: a point is not finite");
    a.col(i) = p_arm0[i];
    b.col(i) = p_cam[i];
  }
  // Collinear points leave a rotation about their line free.
  const Eigen::Matrix3Xd centred = a.colwise() - a.rowwise().mean();
  const Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(centred);
  if (svd.singularValues()(1) < 1e-3 * std::max(1e-9, svd.singularValues()(0)) ||
      svd.singularValues()(1) < 1e-4) {
    return Status::Error("hand-eye: the arm's points lie on a line; spread the calibration poses");
  }
  HandEyeFit fit;
  fit.T_cam_arm0.matrix() = Eigen::umeyama(a, b, false);
  double sum2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double r = (fit.T_cam_arm0 * p_arm0[i] - p_cam[i]).norm();
    sum2 += r * r;
    fit.max_residual_m = std::max(fit.max_residual_m, r);
  }
  fit.rms_residual_m = std::sqrt(sum2 / n);
  fit.points = n;
  return fit;
}

}  // namespace rover
