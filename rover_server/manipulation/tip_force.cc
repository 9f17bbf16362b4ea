#include "rover_server/manipulation/tip_force.h"

#include <cmath>
#include <cstdio>

namespace rover {

TipForceEstimate EstimateTipForce(const MicroArmKinematics& kinematics, ArmTool tool, const MicroArmJoints& q,
                                  const std::array<double, 2>& microstrain,
                                  const std::array<double, 2>& gain, double min_conditioning) {
  TipForceEstimate out;
  const Eigen::Matrix<double, 3, 5> j = kinematics.PositionJacobian(tool, q);
  const Eigen::Vector3d x1(std::cos(q[0]), std::sin(q[0]), 0.0);
  const Eigen::Vector3d z0 = Eigen::Vector3d::UnitZ();
  // tau_k = J_k . (f_h x1 + f_z z0), k = joints 2 and 3.
  Eigen::Matrix2d m;
  m << j.col(1).dot(x1), j.col(1).dot(z0), j.col(2).dot(x1), j.col(2).dot(z0);
  const auto& c = kinematics.constants();
  out.conditioning = std::abs(m.determinant()) / (c.a2_m * c.a3_m);
  if (!(out.conditioning >= min_conditioning) || out.conditioning == 0.0) {
    char text[160];
    std::snprintf(text, sizeof(text),
                  "the elbow is nearly straight (conditioning %.3f < %.3f): the gauges cannot resolve the tip force",
                  out.conditioning, min_conditioning);
    out.why = text;
    return out;
  }
  const Eigen::Vector2d tau(microstrain[0] / gain[0], microstrain[1] / gain[1]);
  const Eigen::Vector2d f = m.inverse() * tau;
  out.force_arm0_n = f.x() * x1 + f.y() * z0;
  out.ok = true;
  return out;
}

}  // namespace rover
