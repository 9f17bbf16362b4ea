#include "common/kinematics/micro_arm_kinematics.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace rover {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kHalfPi = kPi / 2.0;

// Table A.1 written out again, so a typo in the library's defaults fails here.
constexpr double kA1 = 0.0752, kA2 = 0.2847, kA3 = 0.2779, kA4 = 0.0363;
constexpr double kD = 0.0508 + 0.0508 + 0.0462;  // D2 + D3 + D4
constexpr double kL5 = 0.0762;

double Wrap(double a) { return std::remainder(a, 2.0 * kPi); }

void ExpectNear(const Eigen::Vector3d& actual, const Eigen::Vector3d& expected, double tol = 1e-12) {
  EXPECT_NEAR(actual.x(), expected.x(), tol) << "actual " << actual.transpose();
  EXPECT_NEAR(actual.y(), expected.y(), tol) << "actual " << actual.transpose();
  EXPECT_NEAR(actual.z(), expected.z(), tol) << "actual " << actual.transpose();
}

MicroArmJoints RandomJoints(std::mt19937& rng) {
  std::uniform_real_distribution<double> t1(0.1, kPi - 0.1), t2(-1.2, 1.2), t3(0.2, 2.6),
      t4(-2.0, 2.0), t5(0.0, 1.2);
  return {t1(rng), t2(rng), t3(rng), t4(rng), t5(rng)};
}

// Hand-worked from the printed matrices: at q = 0 every link lies along x1 and the lateral
// offsets add along y1 (= z2), so the tip is at full extent.
TEST(MicroArmKinematicsTest, ZeroPoseTipIsFullExtent) {
  const MicroArmKinematics k;
  const Eigen::Isometry3d t05 = k.T05({0, 0, 0, 0, 0});
  ExpectNear(t05.translation(), {kA1 + kA2 + kA3 + kA4 + kL5, kD, 0.0});
  // Frames 2..5 are frame 1 turned -90 deg about x: y points down, z along the pitch axes.
  ExpectNear(t05.linear().col(0), {1, 0, 0});
  ExpectNear(t05.linear().col(1), {0, 0, -1});
  ExpectNear(t05.linear().col(2), {0, 1, 0});
}

TEST(MicroArmKinematicsTest, EachJointAtNinetyDegreesMatchesHandWorkedTip) {
  const MicroArmKinematics k;
  struct Case {
    int joint;
    Eigen::Vector3d tip;
  };
  const Case cases[] = {
      // Base yaw carries the whole arm from +x0 to +y0.
      {0, {-kD, kA1 + kA2 + kA3 + kA4 + kL5, 0.0}},
      // Shoulder down: everything after A1 hangs straight down.
      {1, {kA1, kD, -(kA2 + kA3 + kA4 + kL5)}},
      // Elbow down: upper arm level, forearm and end effector hang.
      {2, {kA1 + kA2, kD, -(kA3 + kA4 + kL5)}},
      // Wrist down.
      {3, {kA1 + kA2 + kA3, kD, -(kA4 + kL5)}},
      // Jaw open 90 deg: the jaw tip swings L5 along -y4, which is up at this pose.
      {4, {kA1 + kA2 + kA3 + kA4, kD, kL5}},
  };
  for (const Case& c : cases) {
    MicroArmJoints q{0, 0, 0, 0, 0};
    q[c.joint] = kHalfPi;
    SCOPED_TRACE("joint " + std::to_string(c.joint + 1));
    ExpectNear(k.T05(q).translation(), c.tip);
    ExpectNear(k.Tool(ArmTool::kGripperScoop, q).position_m, c.tip);
  }
}

TEST(MicroArmKinematicsTest, ToolsAtZeroPoseSitWhereFrameFourPutsThem) {
  const MicroArmKinematics k;
  const auto& c = k.constants();
  const MicroArmJoints zero{0, 0, 0, 0, 0};
  const double wrist_x = kA1 + kA2 + kA3;
  const ToolPose scoop = k.Tool(ArmTool::kGripperScoop, zero);
  ExpectNear(scoop.pointing, {1, 0, 0});
  const ToolPose abrader = k.Tool(ArmTool::kAbrader, zero);
  ExpectNear(abrader.position_m, {wrist_x - (kA4 + c.abrader_ldr_m), kD, 0.0});
  ExpectNear(abrader.pointing, {-1, 0, 0});
  const ToolPose camera = k.Tool(ArmTool::kMicroCamera, zero);
  ExpectNear(camera.position_m, {wrist_x + kA4 + c.camera_x_m, kD, c.camera_y_m});
  ExpectNear(camera.pointing, {0, 0, 1});  // -y4 is up at q = 0
}

TEST(MicroArmKinematicsTest, PositionJacobianMatchesFiniteDifferences) {
  const MicroArmKinematics k;
  std::mt19937 rng(7);
  constexpr double kH = 1e-6;
  for (int trial = 0; trial < 50; ++trial) {
    const MicroArmJoints q = RandomJoints(rng);
    for (ArmTool tool : {ArmTool::kGripperScoop, ArmTool::kAbrader, ArmTool::kMicroCamera}) {
      const Eigen::Matrix<double, 3, 5> j = k.PositionJacobian(tool, q);
      for (int i = 0; i < 5; ++i) {
        MicroArmJoints plus = q, minus = q;
        plus[i] += kH;
        minus[i] -= kH;
        const Eigen::Vector3d fd =
            (k.Tool(tool, plus).position_m - k.Tool(tool, minus).position_m) / (2.0 * kH);
        EXPECT_LT((j.col(i) - fd).norm(), 1e-8)
            << "tool " << static_cast<int>(tool) << " joint " << i + 1 << " trial " << trial;
      }
    }
  }
}

TEST(MicroArmKinematicsTest, JawJointMovesOnlyTheScoop) {
  const MicroArmKinematics k;
  std::mt19937 rng(11);
  const MicroArmJoints q = RandomJoints(rng);
  EXPECT_GT(k.PositionJacobian(ArmTool::kGripperScoop, q).col(4).norm(), 0.5 * kL5);
  EXPECT_EQ(k.PositionJacobian(ArmTool::kAbrader, q).col(4).norm(), 0.0);
  EXPECT_EQ(k.PositionJacobian(ArmTool::kMicroCamera, q).col(4).norm(), 0.0);
}

// The appendix's IK relations, checked against the FK they invert. Each pins one reading of the
// printed equations (see micro_arm_kinematics.cc).
class AppendixInverseRelationsTest : public ::testing::Test {
 protected:
  struct Planar {
    double theta1;
    Eigen::Vector3d x1;  // the arm's in-plane horizontal direction in frame 0
    double ptp_x, ptp_y, ptp_z;  // A.6-A.8
  };
  Planar ToPlane(const Eigen::Vector3d& p, double theta1) const {
    Planar out;
    out.theta1 = theta1;
    out.x1 = {std::cos(theta1), std::sin(theta1), 0.0};
    out.ptp_x = p.x() * std::cos(theta1) + p.y() * std::sin(theta1) - kA1;
    out.ptp_y = -p.x() * std::sin(theta1) + p.y() * std::cos(theta1) - kD;
    out.ptp_z = p.z();
    return out;
  }
  MicroArmKinematics k_;
};

TEST_F(AppendixInverseRelationsTest, BaseYawA4RecoversThetaOne) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    const MicroArmJoints q = RandomJoints(rng);
    const Eigen::Vector3d p = k_.T05(q).translation();
    const double ex1 = std::sqrt(p.x() * p.x() + p.y() * p.y() - kD * kD);
    // A.4 when the tip is ahead of joint 1's axis along x1, A.5 when the arm folds back past it.
    const double x1_reach = ToPlane(p, q[0]).ptp_x + kA1;
    const double theta1 =
        std::atan2(p.y(), p.x()) - std::atan2(kD, x1_reach >= 0.0 ? ex1 : -ex1);
    EXPECT_NEAR(Wrap(theta1 - q[0]), 0.0, 1e-9) << "x1 reach " << x1_reach;
    EXPECT_NEAR(ToPlane(p, q[0]).ptp_y, 0.0, 1e-12);  // the tip lies in the arm's plane
  }
}

TEST_F(AppendixInverseRelationsTest, WristLawOfCosinesNeedsMinusAThreeSquared) {
  std::mt19937 rng(5);
  int printed_wrong = 0;
  for (int trial = 0; trial < 50; ++trial) {
    MicroArmJoints q = RandomJoints(rng);
    q[4] = 0.0;  // A.9-A.11 take the closed jaw's tip
    const auto t = k_.FrameTransforms(q);
    const Planar tip = ToPlane(t[5].translation(), q[0]);
    // The pointing vector n is x4, expressed in the arm's plane (horizontal, vertical).
    const Eigen::Vector3d x4 = t[4].linear().col(0);
    const double n_x = x4.dot(tip.x1), n_z = x4.z();
    // A.9-A.11 read in the plane: the wrist is the tip minus the tool length along n.
    const double wx = tip.ptp_x - (kA4 + kL5) * n_x;
    const double wz = tip.ptp_z - (kA4 + kL5) * n_z;
    const Planar wrist = ToPlane(t[4].translation(), q[0]);
    ASSERT_NEAR(wx, wrist.ptp_x, 1e-12);
    ASSERT_NEAR(wz, wrist.ptp_z, 1e-12);
    // A.16 (elbow) as printed.
    const double r2 = wx * wx + wz * wz;
    const double cos3 = (r2 - (kA2 * kA2 + kA3 * kA3)) / (2.0 * kA2 * kA3);
    EXPECT_NEAR(cos3, std::cos(q[2]), 1e-9);
    // A.12 (shoulder) with -A3^2: one of its branches is the true theta2.
    const double r = std::sqrt(r2);
    const double cos_psi = (r2 + kA2 * kA2 - kA3 * kA3) / (2.0 * kA2 * r);
    const double psi = std::atan2(std::sqrt(1.0 - cos_psi * cos_psi), cos_psi);
    const double base = std::atan2(wz, wx);
    const double branch_a = -(base + psi), branch_b = -(base - psi);
    EXPECT_NEAR(std::min(std::abs(Wrap(branch_a - q[1])), std::abs(Wrap(branch_b - q[1]))), 0.0,
                1e-9);
    // As printed (+A3^2) it is not even a cosine most of the time, and never the right one.
    const double printed = (r2 + kA2 * kA2 + kA3 * kA3) / (2.0 * kA2 * r);
    if (std::abs(printed - cos_psi) > 0.05) ++printed_wrong;
    // A.18: with n = x4 the three pitches add up to n's planar angle.
    EXPECT_NEAR(Wrap(std::atan2(-n_z, n_x) - (q[1] + q[2] + q[3])), 0.0, 1e-9);
  }
  EXPECT_EQ(printed_wrong, 50);
}

TEST_F(AppendixInverseRelationsTest, CameraWristLengthIsTheHypotenuse) {
  const auto& c = k_.constants();
  const double phi = std::atan(c.camera_y_m / (kA4 + c.camera_x_m));  // A.22
  const double gamma = kHalfPi - phi;                                 // A.23
  std::mt19937 rng(9);
  for (int trial = 0; trial < 20; ++trial) {
    const MicroArmJoints q = RandomJoints(rng);
    const auto t = k_.FrameTransforms(q);
    const ToolPose cam = k_.Tool(ArmTool::kMicroCamera, q);
    const Eigen::Vector3d x1(std::cos(q[0]), std::sin(q[0]), 0.0);
    const double n_x = cam.pointing.dot(x1), n_z = cam.pointing.z();
    // A.28-A.30 turn the view direction into the wrist-to-camera direction.
    const double new_x = std::cos(gamma) * n_x + std::sin(gamma) * n_z;
    const double new_z = -std::sin(gamma) * n_x + std::cos(gamma) * n_z;
    const Eigen::Vector3d wrist_to_cam = cam.position_m - t[4].translation();
    const double length = std::hypot(kA4 + c.camera_x_m, c.camera_y_m);
    EXPECT_NEAR(wrist_to_cam.norm(), length, 1e-12);  // not sqrt(YCAM^2) as A.24 prints
    EXPECT_NEAR(wrist_to_cam.dot(x1), new_x * length, 1e-12);  // A.31
    EXPECT_NEAR(wrist_to_cam.z(), new_z * length, 1e-12);
    // A.32 for the camera needs +pi/2 where it prints +phi.
    EXPECT_NEAR(Wrap(std::atan2(-n_z, n_x) + kHalfPi - (q[1] + q[2] + q[3])), 0.0, 1e-9);
  }
}

TEST_F(AppendixInverseRelationsTest, AbraderSitsBehindTheWristAlongMinusN) {
  const auto& c = k_.constants();
  std::mt19937 rng(13);
  for (int trial = 0; trial < 20; ++trial) {
    const MicroArmJoints q = RandomJoints(rng);
    const auto t = k_.FrameTransforms(q);
    const Eigen::Vector3d n = t[4].linear().col(0);  // A.32 with phi = 0: n is x4
    // A.28-A.31 with gamma = pi: wrist = P - (-n) (A4 + LDR).
    const Eigen::Vector3d wrist =
        k_.Tool(ArmTool::kAbrader, q).position_m + n * (kA4 + c.abrader_ldr_m);
    ExpectNear(wrist, t[4].translation(), 1e-12);
  }
}

}  // namespace
}  // namespace rover
