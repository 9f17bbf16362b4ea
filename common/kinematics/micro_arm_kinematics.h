#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rover {

// Joint angles theta1..theta5 of appendix A, radians. Same layout as the hardware seam's
// JointAngles (rover_server/hardware/arm.h), which this library cannot name.
using MicroArmJoints = std::array<double, 5>;

// Table A.1, plus the end-effector tool offsets that appendix A names (LDR, XCAM, YCAM in
// A.21-A.24) but never gives values for; those three are our assumptions, sized to the
// end effector's ~4 cm body and marked as such.
struct MicroArmConstants {
  double a1_m = 0.0752;  // joint 1 axis to joint 2 along x1
  double a2_m = 0.2847;  // upper arm (link 2)
  double a3_m = 0.2779;  // forearm (link 3)
  double a4_m = 0.0363;  // wrist axis to the end effector's centre along x4
  double d2_m = 0.0508;  // lateral offsets along the pitch axes; their sum puts the arm's plane
  double d3_m = 0.0508;  //   D2 + D3 + D4 = 0.1478 m to the side of joint 1's axis
  double d4_m = 0.0462;
  double l5_m = 0.0762;  // scoop jaw length: the jaw tip is L5 from the end effector's centre
  double abrader_ldr_m = 0.040;  // assumed: LDR, abrader face beyond A4 (behind the wrist, -x4)
  double camera_x_m = 0.0;       // assumed: XCAM, camera along x4 beyond A4
  double camera_y_m = 0.030;     // assumed: YCAM, camera's offset to the -y4 side
};

// The multifunction end effector's tools (thesis 2.1.2, A.2.5).
enum class ArmTool { kGripperScoop, kAbrader, kMicroCamera };

// Where a tool is and which way it works, in some frame.
struct ToolPose {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d pointing = Eigen::Vector3d::UnitX();  // unit: scoop opening, abrader face, view
};

// MicroArm-I forward kinematics exactly as appendix A's chain T01 T12 T23 T34 T45, derived
// again from first principles (see the .cc for what the printed equations get wrong), with tool
// points and the positional Jacobian. Frame 0 is the arm base: z along joint 1's axis (up on a
// level rover), x where theta1 = 0 points the arm. Joint 1 yaws about z0; joints 2-4 pitch about
// parallel axes perpendicular to the arm's plane; positive theta2..theta4 pitch the arm *down*
// (towards -z0 when theta1's x1 points forward). Joint 5 opens the clamshell jaw: positive
// theta5 swings the jaw tip towards -y4.
//
// Tools in frame 4 (origin on the wrist axis, x4 along the end effector):
//   gripper-scoop  jaw tip (A4 + L5 cos t5, -L5 sin t5, 0), working along +x4   (T45 itself)
//   abrader        face   (-(A4 + LDR), 0, 0),            working along -x4   (A.19-A.21, A.31)
//   micro-camera   lens   (A4 + XCAM, -YCAM, 0),          viewing along -y4   (A.22-A.23, A.31)
// All three tool points lie in the arm's plane (z4 = 0), as the appendix's planar IK assumes.
class MicroArmKinematics {
 public:
  explicit MicroArmKinematics(const MicroArmConstants& constants = {});

  const MicroArmConstants& constants() const { return c_; }

  // T_{i-1,i} for i = 1..5, as printed in appendix A.
  Eigen::Isometry3d LinkTransform(int i, const MicroArmJoints& q_rad) const;
  // T_0i for i = 0..5 (T_00 = identity).
  std::array<Eigen::Isometry3d, 6> FrameTransforms(const MicroArmJoints& q_rad) const;
  // T05: the frame appendix A calls the end effector; its origin is the scoop's jaw tip (A.1-A.3).
  Eigen::Isometry3d T05(const MicroArmJoints& q_rad) const;

  // A tool's point and working direction, in frame 4 and in frame 0.
  ToolPose ToolInFrame4(ArmTool tool, double theta5_rad) const;
  ToolPose Tool(ArmTool tool, const MicroArmJoints& q_rad) const;

  // d(tool point in frame 0) / dq, 3 x 5. Column 5 is zero for tools that joint 5 does not move.
  Eigen::Matrix<double, 3, 5> PositionJacobian(ArmTool tool, const MicroArmJoints& q_rad) const;
  // The same for any point fixed in frame 4 (the wrist, a probe on the end effector's body).
  Eigen::Matrix<double, 3, 5> PointJacobian(const MicroArmJoints& q_rad,
                                            const Eigen::Vector3d& p_frame4_m) const;

 private:
  MicroArmConstants c_;
};

}  // namespace rover
