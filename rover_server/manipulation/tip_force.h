#pragma once

#include <array>
#include <string>

#include <Eigen/Core>

#include "common/kinematics/micro_arm_kinematics.h"

namespace rover {

struct TipForceEstimate {
  bool ok = false;
  Eigen::Vector3d force_arm0_n = Eigen::Vector3d::Zero();  // on the tool, in frame 0
  double conditioning = 0.0;  // |det| of the planar sub-Jacobian / (A2 A3): 1 at a right-angled elbow
  std::string why;            // when !ok
};

// The tool-tip force from the two links' strain gauges (thesis 2.2.2). The gauges read the
// bending at the roots of links 2 and 3, i.e. the pitch-joint torques tau2, tau3 = J2^T F, J3^T F
// (J the tool point's positional Jacobian, times each gauge's gain). Three force components, two
// readings: the 3 x 2 sub-Jacobian [J2 J3] is not square, as the thesis says. We solve it in the
// arm's vertical plane: the pitch axes z2 = z3 are normal to that plane, so J2 and J3 lie in it and
// an out-of-plane force bends neither link -- it is unobservable, and we report zero for it. In
// the plane's (x1, z0) basis the 2 x 2 block is square and invertible away from a straight elbow;
// this is exactly the minimum-norm (pseudo-inverse) solution of the 3 x 2 system, computed
// without an SVD and with an explicit conditioning check instead of a silent blow-up.
// `microstrain_per_n_m` are the gauges' calibrated gains; below `min_conditioning` it refuses.
TipForceEstimate EstimateTipForce(const MicroArmKinematics& kinematics, ArmTool tool, const MicroArmJoints& q_rad,
                                  const std::array<double, 2>& microstrain,
                                  const std::array<double, 2>& microstrain_per_n_m, double min_conditioning);

}  // namespace rover
