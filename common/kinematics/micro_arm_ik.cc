#include "common/kinematics/micro_arm_ik.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

// Appendix A.2 derived again from the forward chain of micro_arm_kinematics.cc.
//
// Base (A.4/A.5). Every tool point lies in the plane z4 = 0, which T12..T34 put at y1 = D, with
// D = D2 + D3 + D4 (the pitch axes z2 = z3 = z4 are y1, and each link steps sideways along them).
// So for a tool point p in frame 0, with x1 = (c1, s1, 0) and y1 = (-s1, c1, 0):
//   p . y1 = -px s1 + py c1 = D   and   p . x1 = px c1 + py s1 = rho.
// Writing (px, py) = R (cos a, sin a), R^2 = rho^2 + D^2, so rho = +-ex1, ex1 = sqrt(px^2 + py^2 -
// D^2), and theta1 = atan2(py, px) - atan2(D, rho): A.4 is rho = +ex1 (the tool ahead of joint 1
// along x1), A.5 rho = -ex1 (the arm folded back over its base). px^2 + py^2 < D^2 has no solution:
// the arm's plane cannot pass through a point that close to joint 1's axis.
//
// Plane (A.6-A.8). In the arm's plane take h along x1 from the shoulder (h = rho - A1, A.6) and z
// up (A.8; T01 leaves z alone). A.7's ptp_y is zero by construction. Let phi = theta2 + theta3 +
// theta4, the down-pitch of x4. From T12 (x2 = (c2, 0, -s2) in frame 1) and the Rz of T23, T34,
// frame 4's axes in (h, z) are x4 = (cos phi, -sin phi) and y4 = (-sin phi, -cos phi); in the
// complex number h - i z that is x4 = e^{i phi}, y4 = i e^{i phi}. A point (a, b, 0) or direction
// (dx, dy, 0) of frame 4 therefore sits at (a + i b) e^{i phi} from the wrist, and
//   wrist = A2 e^{i theta2} + A3 e^{i (theta2 + theta3)}.
//
// Pointing (A.18, A.28-A.32). A tool working along (dx, dy) in frame 4 points along n = (n_h, n_z)
// when phi = atan2(-n_z, n_h) - atan2(dy, dx). For the scoop (dx, dy) = (1, 0): A.18 exactly. For
// the camera (0, -1): phi = atan2(-n_z, n_h) + pi/2 (A.32 prints + phi, A.22's small angle, which
// is the direction to the lens, not the view). For the abrader (-1, 0): phi = atan2(-n_z, n_h) - pi
// (A.19/A.20's gamma = pi; the appendix's n is then x4, the opposite of the face's direction; here
// n is always the tool's working direction, as the forward kinematics reports it).
//
// Wrist (A.9-A.11, A.19-A.27, A.31). wrist = tool - (a + i b) e^{i phi}, with (a, b) the tool
// point in frame 4: the scoop's jaw tip (A4 + L5 cos t5, -L5 sin t5) (A.27's A4 + L5 is the closed
// jaw), the abrader's face (-(A4 + LDR), 0), the camera's lens (A4 + XCAM, -YCAM) (A.24's length
// sqrt(YCAM^2) drops the A4 + XCAM term). A.9-A.11 subtract from the raw Px, Pz; they hold only in
// the plane, after A.6 removes A1 and the base rotation.
//
// Elbow (A.16). |wrist|^2 = r^2 = A2^2 + A3^2 + 2 A2 A3 cos theta3, as printed; theta3 =
// atan2(+-sqrt(1 - c3^2), c3). Shoulder (A.12-A.15): the printed cos(psi) has +A3^2 where the law of
// cosines has -A3^2; and the four printed theta2 are two distinct values, one per elbow branch. We
// take theta2 = arg(wrist) - atan2(A3 s3, A2 + A3 c3), which is the law-of-cosines psi with its
// sign tied to theta3's, and needs no acos (exact to rounding at full stretch). Wrist pitch:
// theta4 = phi - theta2 - theta3.
namespace rover {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
// |cos theta3| may exceed 1 by rounding at full stretch or full fold; beyond this it is a miss.
constexpr double kReachSlack = 1e-12;

double Wrap(double a) {
  a = std::remainder(a, kTwoPi);
  if (a <= -kPi) a += kTwoPi;
  return a;
}

// The representative of `a` (mod 2 pi) inside the range, or the wrapped angle when none is.
double FitToRange(double a, const JointRange& range) {
  const double w = Wrap(a);
  for (double candidate : {w, w + kTwoPi, w - kTwoPi}) {
    if (range.Contains(candidate)) return candidate;
  }
  return w;
}

// A tool's point and working direction in frame 4 (as MicroArmKinematics::ToolInFrame4), as plain
// numbers: the point (a, b) and direction angle atan2(dy, dx).
struct PlanarTool {
  double a, b, direction_rad;
};

PlanarTool ToolInPlane(const MicroArmConstants& c, ArmTool tool, double theta5) {
  switch (tool) {
    case ArmTool::kGripperScoop:
      return {c.a4_m + c.l5_m * std::cos(theta5), -c.l5_m * std::sin(theta5), 0.0};
    case ArmTool::kAbrader:
      return {-(c.a4_m + c.abrader_ldr_m), 0.0, kPi};
    case ArmTool::kMicroCamera:
      return {c.a4_m + c.camera_x_m, -c.camera_y_m, -0.5 * kPi};
  }
  return {0.0, 0.0, 0.0};
}

bool Finite(const Eigen::Vector3d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

std::string Format(const char* format, double a = 0, double b = 0, double c = 0, double d = 0) {
  char text[320];
  std::snprintf(text, sizeof(text), format, a, b, c, d);
  return text;
}

double Deg(double rad) { return rad * 180.0 / kPi; }

}  // namespace

MicroArmIkLimits MicroArmIkLimits::Thesis() {
  MicroArmIkLimits limits;
  const double d = kPi / 180.0;
  limits.joints = {JointRange{0.0, kPi}, JointRange{-0.5 * kPi, 0.5 * kPi}, JointRange{0.0, 175.0 * d},
                   JointRange{-170.0 * d, 170.0 * d}, JointRange{-10.0 * d, 100.0 * d}};
  return limits;
}

MicroArmIk::MicroArmIk(const MicroArmKinematics& kinematics, const MicroArmIkLimits& limits,
                       double pointing_tolerance_rad)
    : kinematics_(kinematics), limits_(limits), pointing_tolerance_sin_(std::sin(pointing_tolerance_rad)) {}

int MicroArmIk::Candidates(const IkRequest& request, std::array<IkCandidate, 4>* out,
                           IkFailure* failure) const {
  auto fail = [&](IkFailure f) {
    if (failure) *failure = f;
    return 0;
  };
  const Eigen::Vector3d& p = request.position_m;
  if (!Finite(p) || !Finite(request.pointing) || !std::isfinite(request.theta5_rad)) {
    return fail(IkFailure::kNotFinite);
  }
  const double n_norm = request.pointing.norm();
  if (!(n_norm > 1e-12)) return fail(IkFailure::kBadPointing);
  const Eigen::Vector3d n = request.pointing / n_norm;
  const MicroArmConstants& c = kinematics_.constants();
  const double offset = c.d2_m + c.d3_m + c.d4_m;
  const double radial2 = p.x() * p.x() + p.y() * p.y();
  const double ex1_2 = radial2 - offset * offset;
  if (ex1_2 < 0.0) return fail(IkFailure::kInsideBaseOffset);
  const double ex1 = std::sqrt(ex1_2);
  const double azimuth = std::atan2(p.y(), p.x());
  const PlanarTool tool = ToolInPlane(c, request.tool, request.theta5_rad);
  const double a2 = c.a2_m, a3 = c.a3_m;

  int count = 0;
  IkFailure geometric = IkFailure::kNone;
  bool any_plane = false;
  for (int branch = 0; branch < 2; ++branch) {
    const double rho = branch == 0 ? ex1 : -ex1;
    const double theta1 = azimuth - std::atan2(offset, rho);
    const double c1 = std::cos(theta1), s1 = std::sin(theta1);
    // The pointing in this branch's plane: along x1 (n_h), up (n_z), and across (out of plane).
    const double n_h = n.x() * c1 + n.y() * s1;
    const double n_across = -n.x() * s1 + n.y() * c1;
    if (std::abs(n_across) > pointing_tolerance_sin_) {
      if (geometric == IkFailure::kNone) geometric = IkFailure::kPointingOutOfPlane;
      continue;
    }
    any_plane = true;
    const double phi = std::atan2(-n.z(), n_h) - tool.direction_rad;
    const double cp = std::cos(phi), sp = std::sin(phi);
    // wrist = tool - (a + i b) e^{i phi}, in (h, -z).
    const double h_w = (rho - c.a1_m) - (tool.a * cp - tool.b * sp);
    const double down_w = -p.z() - (tool.a * sp + tool.b * cp);
    const double r2 = h_w * h_w + down_w * down_w;
    double c3 = (r2 - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
    if (c3 > 1.0 + kReachSlack) {
      geometric = IkFailure::kTooFar;
      continue;
    }
    if (c3 < -1.0 - kReachSlack) {
      geometric = IkFailure::kTooClose;
      continue;
    }
    c3 = std::clamp(c3, -1.0, 1.0);
    const double s3_abs = std::sqrt(std::max(0.0, 1.0 - c3 * c3));
    const double arg_w = std::atan2(down_w, h_w);
    for (int elbow = 0; elbow < 2; ++elbow) {
      if (elbow == 1 && s3_abs == 0.0) break;  // one solution at full stretch or fold
      const double s3 = elbow == 0 ? s3_abs : -s3_abs;
      IkCandidate& cand = (*out)[count++];
      const double theta3 = std::atan2(s3, c3);
      const double theta2 = arg_w - std::atan2(a3 * s3, a2 + a3 * c3);
      const double theta4 = phi - theta2 - theta3;
      const double raw[5] = {theta1, theta2, theta3, theta4, request.theta5_rad};
      cand.reaching_forward = branch == 0;
      cand.elbow_up = s3 >= 0.0;
      cand.violated_joint = -1;
      for (int j = 0; j < 5; ++j) {
        // The jaw's angle is the caller's, not wrapped: 370 deg is not 10 deg to a jaw.
        cand.q_rad[j] = j == 4 ? raw[j] : FitToRange(raw[j], limits_.joints[j]);
        if (cand.violated_joint < 0 && !limits_.joints[j].Contains(cand.q_rad[j])) cand.violated_joint = j;
      }
    }
  }
  if (count == 0) {
    // Prefer reporting reach over the pointing when a branch had a plane at all.
    return fail(any_plane ? geometric : IkFailure::kPointingOutOfPlane);
  }
  if (failure) *failure = IkFailure::kNone;
  return count;
}

IkResult MicroArmIk::Solve(const IkRequest& request) const {
  std::array<IkCandidate, 4> candidates;
  IkResult result;
  const int count = Candidates(request, &candidates, &result.failure);
  if (count == 0) return result;
  int best = -1;
  auto rank = [](const IkCandidate& c) { return (c.elbow_up ? 2 : 0) + (c.reaching_forward ? 1 : 0); };
  for (int i = 0; i < count; ++i) {
    const IkCandidate& c = candidates[i];
    if (c.violated_joint >= 0) continue;
    if (best < 0 || rank(c) > rank(candidates[best])) best = i;
  }
  if (best < 0) {
    result.failure = IkFailure::kJointLimits;
    return result;
  }
  result.q_rad = candidates[best].q_rad;
  return result;
}

std::string MicroArmIk::Explain(const IkRequest& request, IkFailure failure) const {
  const MicroArmConstants& c = kinematics_.constants();
  const Eigen::Vector3d& p = request.position_m;
  const std::string where = std::string(ArmToolName(request.tool)) +
                            Format(" target (%.4f, %.4f, %.4f) m in the arm frame", p.x(), p.y(), p.z());
  switch (failure) {
    case IkFailure::kNone:
      return "reachable";
    case IkFailure::kNotFinite:
      return "the target or pointing is not a finite number";
    case IkFailure::kBadPointing:
      return "the pointing vector is zero";
    case IkFailure::kInsideBaseOffset:
      return where + Format(": %.4f m from joint 1's axis, closer than the arm's lateral offset D2+D3+D4 = %.4f m",
                            std::hypot(p.x(), p.y()), c.d2_m + c.d3_m + c.d4_m);
    case IkFailure::kPointingOutOfPlane:
      return where + Format(": pointing (%.3f, %.3f, %.3f) leaves the arm's vertical plane; the arm has no wrist "
                            "yaw, so a tool can only point within that plane",
                            request.pointing.x(), request.pointing.y(), request.pointing.z());
    case IkFailure::kTooFar:
      return where + Format(": out of reach, the wrist would be beyond A2+A3 = %.4f m from the shoulder",
                            c.a2_m + c.a3_m);
    case IkFailure::kTooClose:
      return where + Format(": too close, the wrist would be within |A2-A3| = %.4f m of the shoulder",
                            std::abs(c.a2_m - c.a3_m));
    case IkFailure::kJointLimits: {
      std::array<IkCandidate, 4> candidates;
      const int count = Candidates(request, &candidates);
      std::string detail;
      for (int i = 0; i < count; ++i) {
        const IkCandidate& k = candidates[i];
        const int j = k.violated_joint;
        if (j < 0) continue;
        if (!detail.empty()) detail += "; ";
        detail += std::string(k.reaching_forward ? "A.4" : "A.5") + (k.elbow_up ? " elbow-up" : " elbow-down") +
                  Format(": theta%.0f = %.1f deg outside [%.1f, %.1f]", j + 1, Deg(k.q_rad[j]),
                         Deg(limits_.joints[j].min_rad), Deg(limits_.joints[j].max_rad));
      }
      return where + ": every solution is outside the joint limits (" + detail + ")";
    }
  }
  return "unknown failure";
}

const char* IkFailureName(IkFailure failure) {
  switch (failure) {
    case IkFailure::kNone:
      return "none";
    case IkFailure::kNotFinite:
      return "not_finite";
    case IkFailure::kBadPointing:
      return "bad_pointing";
    case IkFailure::kInsideBaseOffset:
      return "inside_base_offset";
    case IkFailure::kPointingOutOfPlane:
      return "pointing_out_of_plane";
    case IkFailure::kTooFar:
      return "too_far";
    case IkFailure::kTooClose:
      return "too_close";
    case IkFailure::kJointLimits:
      return "joint_limits";
  }
  return "unknown";
}

const char* ArmToolName(ArmTool tool) {
  switch (tool) {
    case ArmTool::kGripperScoop:
      return "scoop";
    case ArmTool::kAbrader:
      return "abrader";
    case ArmTool::kMicroCamera:
      return "camera";
  }
  return "tool";
}

bool ParseArmTool(const std::string& name, ArmTool* tool) {
  if (name == "scoop" || name == "gripper" || name == "gripper-scoop") {
    *tool = ArmTool::kGripperScoop;
  } else if (name == "abrader") {
    *tool = ArmTool::kAbrader;
  } else if (name == "camera" || name == "micro-camera") {
    *tool = ArmTool::kMicroCamera;
  } else {
    return false;
  }
  return true;
}

}  // namespace rover
