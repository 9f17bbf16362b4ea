#include "rover_server/manipulation/arm_controller.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "rover_server/manipulation/hand_eye.h"
#include "rover_server/manipulation/tip_force.h"
#include "tests/manipulation/arm_test_yard.h"

namespace rover {
namespace {

using testing::ArmYard;
using testing::FlatYard;

TEST(ArmControllerTest, RefusesToMoveBeforeHoming) {
  ArmYard yard(FlatYard(0.3));
  EXPECT_FALSE(yard.controller->homed());
  const JointAngles before = yard.arm->TrueJoints();
  const ArmStatus s = yard.controller->MoveJoints(yard.controller->StowJoints(), {});
  EXPECT_EQ(s.kind, ArmErrorKind::kNotHomed);
  EXPECT_EQ(yard.arm->TrueJoints(), before);
}

TEST(ArmControllerTest, HomingFindsEveryEncoderOffsetWithinOneDegree) {
  double worst_deg = 0.0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    proto::SimArmOptions sim = DefaultSimArmOptions();
    sim.set_seed(seed);
    ArmYard yard(FlatYard(0.3), DefaultManipulationOptions(), false, sim);
    const ArmStatus s = yard.controller->Home({});
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_TRUE(yard.controller->homed());
    const JointAngles truth = yard.arm->EncoderOffsetsRad();
    const MicroArmJoints found = yard.controller->EncoderOffsetsRad();
    for (int j = 0; j < kArmJoints; ++j) {
      const double error_deg = RadToDeg(std::abs(found[j] - truth[j]));
      worst_deg = std::max(worst_deg, error_deg);
      EXPECT_LT(error_deg, 1.0) << "seed " << seed << " joint " << j + 1;
    }
    // Stowed afterwards, and the estimate of the joints matches the truth as well as the offsets do.
    const JointAngles q = yard.arm->TrueJoints();
    const MicroArmJoints est = yard.controller->JointsRad();
    for (int j = 0; j < kArmJoints; ++j) EXPECT_NEAR(est[j], q[j], DegToRad(1.0));
  }
  EXPECT_GT(worst_deg, 0.02);  // the windows' placement error is real and shows
}

TEST(ArmControllerTest, HomingOnRequestWorksFromAnywhere) {
  ArmYard yard(FlatYard(0.3));
  ASSERT_TRUE(yard.controller->Home({}).ok());
  ASSERT_TRUE(yard.controller->MoveTool(ArmTool::kGripperScoop, {0.6, 0.1, 0.15}, {0, 0, -1}, 0.0, {}).ok());
  const ArmStatus again = yard.controller->Home({});
  ASSERT_TRUE(again.ok()) << again.message;
  for (bool on : yard.arm->ReadHomeSensors()) EXPECT_TRUE(on);
}

TEST(ArmControllerTest, UnreachableTargetIsAnErrorAndTheArmDoesNotMove) {
  ArmYard yard(FlatYard(0.3));
  ASSERT_TRUE(yard.controller->Home({}).ok());
  const JointAngles before = yard.arm->TrueJoints();
  const ArmStatus far = yard.controller->MoveTool(ArmTool::kGripperScoop, {1.5, 0.0, 0.0}, {0, 0, -1}, 0.0, {});
  EXPECT_EQ(far.kind, ArmErrorKind::kUnreachable);
  EXPECT_NE(far.message.find("out of reach"), std::string::npos) << far.message;
  // A straight line whose end is out of reach: nothing moves, not even the reachable part.
  const ArmStatus line = yard.controller->MoveToolLinear(ArmTool::kGripperScoop, {1.2, 0.0, 0.1}, {0, 0, -1}, 0.0, 0.01, {});
  EXPECT_EQ(line.kind, ArmErrorKind::kUnreachable);
  EXPECT_EQ(yard.arm->TrueJoints(), before);
  // Outside a joint's range.
  MicroArmJoints q = yard.controller->StowJoints();
  q[1] = DegToRad(-100.0);
  const ArmStatus limits = yard.controller->MoveJoints(q, {});
  EXPECT_EQ(limits.kind, ArmErrorKind::kUnreachable);
  EXPECT_NE(limits.message.find("theta2"), std::string::npos) << limits.message;
  EXPECT_EQ(yard.arm->TrueJoints(), before);
}

TEST(ArmControllerTest, ToolGoesWhereTheRoverFrameSays) {
  ArmYard yard(FlatYard(0.3));
  ASSERT_TRUE(yard.controller->Home({}).ok());
  const Eigen::Vector3d goal(0.62, -0.08, 0.12);
  ASSERT_TRUE(yard.controller->MoveTool(ArmTool::kMicroCamera, goal, {0, 0, -1}, 0.0, {}).ok());
  const ToolPose truth = yard.arm->ToolInWorld(ArmTool::kMicroCamera);
  // Homing's ~0.5 deg per joint over the arm's half-metre: millimetres.
  EXPECT_LT((yard.ToRover(truth.position_m) - goal).norm(), 0.01);
  EXPECT_LT(truth.pointing.z(), -0.99);
}

TEST(TipForceTest, RecoversAnInPlaneForceFromTheTwoGauges) {
  const MicroArmKinematics k;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  const std::array<double, 2> gain{23.0, 23.0};
  for (int trial = 0; trial < 50; ++trial) {
    const MicroArmJoints q{1.2, -0.3 + 0.01 * trial, 1.4, 0.4, 0.2};
    const Eigen::Vector3d x1(std::cos(q[0]), std::sin(q[0]), 0.0);
    const Eigen::Vector3d across(-std::sin(q[0]), std::cos(q[0]), 0.0);
    const Eigen::Vector3d in_plane = u(rng) * x1 + u(rng) * Eigen::Vector3d::UnitZ();
    // An out-of-plane part bends neither pitch joint: it cannot be seen, and must not spoil the rest.
    const Eigen::Vector3d applied = in_plane + u(rng) * across;
    const Eigen::Matrix<double, 5, 1> tau = k.PositionJacobian(ArmTool::kAbrader, q).transpose() * applied;
    const TipForceEstimate f = EstimateTipForce(k, ArmTool::kAbrader, q, {gain[0] * tau(1), gain[1] * tau(2)}, gain, 0.05);
    ASSERT_TRUE(f.ok) << f.why;
    EXPECT_LT((f.force_arm0_n - in_plane).norm(), 1e-9);
  }
  // A straight elbow cannot tell the force's direction: refused, with the reason.
  const TipForceEstimate straight = EstimateTipForce(k, ArmTool::kGripperScoop, {1.2, 0.3, 0.0, 0.0, 0.0}, {10, 5}, gain, 0.05);
  EXPECT_FALSE(straight.ok);
  EXPECT_NE(straight.why.find("straight"), std::string::npos);
}

TEST(TipForceTest, ReadsTheSimulatedArmsPushThroughItsGauges) {
  // The abrader pressed on a broad rock: the sim's spring force against the estimate.
  ArmYard yard(FlatYard(0.5, {{0.62, 0.0, 0.08, 0.04, 0.0, false}}));
  ASSERT_TRUE(yard.controller->Home({}).ok());
  // Close in the abrader cannot point straight down (theta4's stop): it tilts in the arm's plane.
  const Eigen::Vector3d above(0.62, 0.0, 0.10), below(0.62, 0.0, 0.0);
  StatusOr<Eigen::Vector3d> n = yard.controller->DownwardPointing(ArmTool::kAbrader, {above, below}, 0.0);
  ASSERT_TRUE(n.ok()) << n.status().message();
  EXPECT_LT(n->z(), -0.85);
  const ArmStatus moved = yard.controller->MoveTool(ArmTool::kAbrader, above, *n, 0.0, {});
  ASSERT_TRUE(moved.ok()) << moved.message;
  bool touched = false;
  const ArmStatus s = yard.controller->MoveToolLinear(
      ArmTool::kAbrader, below, *n, 0.0, 0.001, {},
      [&] { return yard.arm->TipForceWorldN().norm() > 8.0; }, &touched);
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_TRUE(touched);
  const Eigen::Vector3d truth = yard.T_world_rover().linear().transpose() * yard.arm->TipForceWorldN();
  const TipForceEstimate f = yard.controller->TipForceRover(ArmTool::kAbrader);
  ASSERT_TRUE(f.ok) << f.why;
  EXPECT_NEAR(f.force_arm0_n.z(), truth.z(), 0.5);
  EXPECT_NEAR(f.force_arm0_n.x(), truth.x(), 0.5);
}

TEST(HandEyeTest, RecoversATransformAndReportsResiduals) {
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0.0, 0.001);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(0.1, -0.2, 0.4);
  std::vector<Eigen::Vector3d> arm, cam;
  for (int i = 0; i < 20; ++i) {
    arm.emplace_back(u(rng), u(rng), u(rng));
    cam.push_back(truth * arm.back() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  StatusOr<HandEyeFit> fit = FitHandEye(arm, cam);
  ASSERT_TRUE(fit.ok()) << fit.status().message();
  EXPECT_LT((fit->T_cam_arm0.translation() - truth.translation()).norm(), 0.002);
  EXPECT_LT(Eigen::AngleAxisd(fit->T_cam_arm0.linear() * truth.linear().transpose()).angle(), 0.01);
  EXPECT_NEAR(fit->rms_residual_m, 0.0017, 0.0008);  // sqrt(3) x 1 mm noise, less the fit's dof
  // Collinear points leave a rotation free: refused.
  std::vector<Eigen::Vector3d> line_arm, line_cam;
  for (int i = 0; i < 6; ++i) {
    line_arm.emplace_back(0.1 * i, 0, 0);
    line_cam.push_back(truth * line_arm.back());
  }
  EXPECT_FALSE(FitHandEye(line_arm, line_cam).ok());
  EXPECT_FALSE(FitHandEye({arm[0], arm[1]}, {cam[0], cam[1]}).ok());
}

}  // namespace
}  // namespace rover
