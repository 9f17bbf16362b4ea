#pragma once

#include <array>
#include <string>

#include <Eigen/Core>

#include "common/kinematics/micro_arm_kinematics.h"

namespace rover {

// Joint ranges the inverse kinematics may use, radians, in appendix A's convention.
struct JointRange {
  double min_rad = 0.0;
  double max_rad = 0.0;
  bool Contains(double q_rad) const { return q_rad >= min_rad && q_rad <= max_rad; }
};

struct MicroArmIkLimits {
  std::array<JointRange, 5> joints;
  // The branches appendix A keeps (theta1 in [0, pi], theta2 in [-pi/2, pi/2], theta3 in [0, pi])
  // intersected with the simulated arm's mechanical stops (rover_server/sim/sim_arm.cc): theta3
  // stops at 175 deg, theta4 at +-170 deg, the jaw at [-10, 100] deg.
  static MicroArmIkLimits Thesis();
};

// Where a tool should be and which way it should work, in frame 0 of appendix A (the arm base).
struct IkRequest {
  ArmTool tool = ArmTool::kGripperScoop;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  // The tool's working direction (ToolPose::pointing: scoop opening, abrader face, camera view).
  // Need not be unit. The arm has no wrist yaw, so it must lie in the arm's vertical plane (within
  // MicroArmIk's pointing tolerance); a vertical pointing always does.
  Eigen::Vector3d pointing = -Eigen::Vector3d::UnitZ();
  double theta5_rad = 0.0;  // the jaw's opening; the scoop's tip moves with it (T45)
};

enum class IkFailure {
  kNone = 0,
  kNotFinite,           // a NaN or infinite input
  kBadPointing,         // a zero pointing vector
  kInsideBaseOffset,    // closer to joint 1's axis than the arm's lateral offset D2 + D3 + D4
  kPointingOutOfPlane,  // pointing leaves the arm's vertical plane
  kTooFar,              // the wrist would be beyond A2 + A3 from the shoulder
  kTooClose,            // the wrist would be within |A2 - A3| of the shoulder
  kJointLimits,         // geometric solutions exist, none inside the limits
};

// One closed-form solution of appendix A.2.
struct IkCandidate {
  MicroArmJoints q_rad{};
  bool reaching_forward = true;  // A.4's theta1 (tip ahead of joint 1 along x1), else A.5's
  bool elbow_up = true;          // theta3 >= 0, the branch A.16 keeps
  int violated_joint = -1;       // first joint (0-based) outside the limits; -1 when inside
};

struct IkResult {
  IkFailure failure = IkFailure::kNone;
  MicroArmJoints q_rad{};  // the selected solution when ok()
  bool ok() const { return failure == IkFailure::kNone; }
};

// MicroArm-I inverse kinematics in closed form after appendix A.2, for each tool of the
// multifunction end effector (A.19-A.32), derived again from the forward chain (see the .cc for
// where the printed equations are wrong and how each step follows from T01..T45).
//
// Solution selection: up to four geometric solutions (A.4/A.5 for theta1 times the two elbow
// branches of A.16), of which those inside the limits are kept; among them the thesis's elbow
// branch (theta3 >= 0) is preferred, then A.4's forward-reaching theta1 (the thesis keeps the
// theta1 in [0, pi]; the limits enforce that). Each (elbow, base) pair is one candidate, so this
// order decides every case.
class MicroArmIk {
 public:
  explicit MicroArmIk(const MicroArmKinematics& kinematics = MicroArmKinematics(),
                      const MicroArmIkLimits& limits = MicroArmIkLimits::Thesis(),
                      double pointing_tolerance_rad = 1e-6);

  // The selected solution, or why there is none. No allocation on any path.
  IkResult Solve(const IkRequest& request) const;
  // Every geometric solution, limits marked; returns how many (0 on a geometric failure, which
  // goes to *failure when given).
  int Candidates(const IkRequest& request, std::array<IkCandidate, 4>* out,
                 IkFailure* failure = nullptr) const;
  // A sentence for people: what failed, with the numbers (built only when asked for).
  std::string Explain(const IkRequest& request, IkFailure failure) const;

  const MicroArmKinematics& kinematics() const { return kinematics_; }
  const MicroArmIkLimits& limits() const { return limits_; }

 private:
  MicroArmKinematics kinematics_;
  MicroArmIkLimits limits_;
  double pointing_tolerance_sin_;
};

const char* IkFailureName(IkFailure failure);
const char* ArmToolName(ArmTool tool);  // "scoop", "abrader", "camera"
// Parses "scoop" (or "gripper"), "abrader", "camera" (or "micro-camera"); false if none of them.
bool ParseArmTool(const std::string& name, ArmTool* tool);

}  // namespace rover
