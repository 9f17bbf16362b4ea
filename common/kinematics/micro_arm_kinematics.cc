#include "common/kinematics/micro_arm_kinematics.h"

#include <cmath>
#include <stdexcept>

// Appendix A, re-derived.
//
// The chain. T01 = Rz(t1). T12 = Trans(A1, D2, 0) Rx(-90 deg) Rz(t2): its rotation block has
// columns (c2, 0, -s2), (-s2, 0, -c2), (0, 1, 0), a proper rotation (x2 x y2 = z2), so z2 = y1 is
// the shoulder's pitch axis and positive t2 tips x2 towards -z1, i.e. down. T23 = Trans(A2, 0, D3)
// Rz(t3) and T34 = Trans(A3, 0, D4) Rz(t4) are pitches about the same (parallel) axis, each link
// advancing along its x and stepping sideways along z by D3, D4. T45 is a pure translation to the
// jaw tip (A4 + L5 cos t5, -L5 sin t5, 0). So the tip at q = 0 is
// (A1 + A2 + A3 + A4 + L5, D2 + D3 + D4, 0) = (0.7503, 0.1478, 0): "0.7 m at full extent". The
// printed matrices are consistent with one another; we use them as printed.
//
// What the printed IK gets wrong or leaves open, found by running it against this FK (each is
// pinned by a test in tests/common/micro_arm_kinematics_test.cc):
//  - A.4/A.5: A.4 holds while the tip is ahead of joint 1's axis along x1, A.5 when the arm folds
//    back past it; "the one in 0..pi" does not always tell them apart.
//  - A.9-A.11 subtract the tool length along n from Px, Pz; they hold only read in the arm's plane
//    (ptp_x, ptp_z of A.6-A.8, where A1 is already removed), and A.10's P_wrist_y is ptp_y = 0.
//  - A.12: the law of cosines gives cos(psi) = (r^2 + A2^2 - A3^2) / (2 A2 r); the print has
//    +A3^2 (design.md lists this slip). A.16 for theta3 is right as printed.
//  - A.18 holds exactly with the gripper's pointing vector n = x4: t2 + t3 + t4 = atan2(-n_z, n_x).
//  - A.24: the camera's wrist length sqrt(YCAM^2) drops the along-x4 term; the distance from the
//    wrist axis to the camera is sqrt((A4 + XCAM)^2 + YCAM^2), which with A.22's phi and A.23's
//    gamma = pi/2 - phi places the camera at (A4 + XCAM, -YCAM) in frame 4 looking along -y4. For
//    n to be the view direction, A.32's "+ phi" must then read "+ pi/2" for the camera.
//  - A.19-A.21 (abrader, gamma = pi, phi = 0) are consistent only if the abrader sits behind the
//    wrist on -x4 and faces -x4, with n still meaning x4: to abrade straight down, ask for n = up.
//  - Table A.1 gives no values for LDR, XCAM, YCAM; MicroArmConstants assumes them.
namespace rover {
namespace {

Eigen::Isometry3d Make(const Eigen::Matrix3d& r, const Eigen::Vector3d& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = r;
  t.translation() = p;
  return t;
}

Eigen::Matrix3d Rz(double a) {
  Eigen::Matrix3d r;
  r << std::cos(a), -std::sin(a), 0.0, std::sin(a), std::cos(a), 0.0, 0.0, 0.0, 1.0;
  return r;
}

}  // namespace

MicroArmKinematics::MicroArmKinematics(const MicroArmConstants& constants) : c_(constants) {}

Eigen::Isometry3d MicroArmKinematics::LinkTransform(int i, const MicroArmJoints& q) const {
  switch (i) {
    case 1:
      return Make(Rz(q[0]), Eigen::Vector3d::Zero());
    case 2: {
      const double c = std::cos(q[1]), s = std::sin(q[1]);
      Eigen::Matrix3d r;
      r << c, -s, 0.0, 0.0, 0.0, 1.0, -s, -c, 0.0;
      return Make(r, {c_.a1_m, c_.d2_m, 0.0});
    }
    case 3:
      return Make(Rz(q[2]), {c_.a2_m, 0.0, c_.d3_m});
    case 4:
      return Make(Rz(q[3]), {c_.a3_m, 0.0, c_.d4_m});
    case 5:
      return Make(Eigen::Matrix3d::Identity(),
                  {c_.a4_m + c_.l5_m * std::cos(q[4]), -c_.l5_m * std::sin(q[4]), 0.0});
    default:
      throw std::out_of_range("MicroArmKinematics::LinkTransform: i must be in 1..5");
  }
}

std::array<Eigen::Isometry3d, 6> MicroArmKinematics::FrameTransforms(const MicroArmJoints& q) const {
  std::array<Eigen::Isometry3d, 6> t;
  t[0] = Eigen::Isometry3d::Identity();
  for (int i = 1; i <= 5; ++i) t[i] = t[i - 1] * LinkTransform(i, q);
  return t;
}

Eigen::Isometry3d MicroArmKinematics::T05(const MicroArmJoints& q) const {
  return FrameTransforms(q)[5];
}

ToolPose MicroArmKinematics::ToolInFrame4(ArmTool tool, double theta5) const {
  ToolPose pose;
  switch (tool) {
    case ArmTool::kGripperScoop:
      pose.position_m = {c_.a4_m + c_.l5_m * std::cos(theta5), -c_.l5_m * std::sin(theta5), 0.0};
      pose.pointing = Eigen::Vector3d::UnitX();
      break;
    case ArmTool::kAbrader:
      pose.position_m = {-(c_.a4_m + c_.abrader_ldr_m), 0.0, 0.0};
      pose.pointing = -Eigen::Vector3d::UnitX();
      break;
    case ArmTool::kMicroCamera:
      pose.position_m = {c_.a4_m + c_.camera_x_m, -c_.camera_y_m, 0.0};
      pose.pointing = -Eigen::Vector3d::UnitY();
      break;
  }
  return pose;
}

ToolPose MicroArmKinematics::Tool(ArmTool tool, const MicroArmJoints& q) const {
  const Eigen::Isometry3d t04 = FrameTransforms(q)[4];
  const ToolPose local = ToolInFrame4(tool, q[4]);
  return {t04 * local.position_m, t04.linear() * local.pointing};
}

Eigen::Matrix<double, 3, 5> MicroArmKinematics::PointJacobian(const MicroArmJoints& q,
                                                              const Eigen::Vector3d& p4) const {
  const auto t = FrameTransforms(q);
  const Eigen::Vector3d p = t[4] * p4;
  Eigen::Matrix<double, 3, 5> j = Eigen::Matrix<double, 3, 5>::Zero();
  // Joint i turns about z_i through o_i: Rz(t_i) is the last factor of T_{i-1,i}, so frame i's
  // z axis and origin are the joint's axis whatever t_i is.
  for (int i = 1; i <= 4; ++i) {
    const Eigen::Vector3d z = t[i].linear().col(2);
    j.col(i - 1) = z.cross(p - t[i].translation());
  }
  return j;
}

Eigen::Matrix<double, 3, 5> MicroArmKinematics::PositionJacobian(ArmTool tool,
                                                                 const MicroArmJoints& q) const {
  Eigen::Matrix<double, 3, 5> j = PointJacobian(q, ToolInFrame4(tool, q[4]).position_m);
  if (tool == ArmTool::kGripperScoop) {
    const Eigen::Matrix3d r04 = FrameTransforms(q)[4].linear();
    j.col(4) = r04 * Eigen::Vector3d(-c_.l5_m * std::sin(q[4]), -c_.l5_m * std::cos(q[4]), 0.0);
  }
  return j;
}

}  // namespace rover
