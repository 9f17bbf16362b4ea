#include "common/kinematics/micro_arm_ik.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

namespace rover {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Joints drawn inside the thesis limits (a hair inside, so a solution on the boundary is not
// lost to rounding).
MicroArmJoints RandomJoints(std::mt19937& rng, const MicroArmIkLimits& limits) {
  MicroArmJoints q;
  for (int j = 0; j < 5; ++j) {
    std::uniform_real_distribution<double> u(limits.joints[j].min_rad + 1e-6, limits.joints[j].max_rad - 1e-6);
    q[j] = u(rng);
  }
  return q;
}

IkRequest RequestFor(const MicroArmKinematics& k, ArmTool tool, const MicroArmJoints& q) {
  const ToolPose pose = k.Tool(tool, q);
  IkRequest r;
  r.tool = tool;
  r.position_m = pose.position_m;
  r.pointing = pose.pointing;
  r.theta5_rad = q[4];
  return r;
}

TEST(MicroArmIkTest, RoundTripIsExactOverTenThousandPosesForEveryTool) {
  const MicroArmKinematics k;
  const MicroArmIk ik(k);
  for (ArmTool tool : {ArmTool::kGripperScoop, ArmTool::kAbrader, ArmTool::kMicroCamera}) {
    std::mt19937 rng(17 + static_cast<int>(tool));
    double worst_m = 0.0, worst_pointing = 0.0;
    // Every pose was reached by joints inside the limits, so every one must be solved: count the
    // failures over all the poses (the first few named) rather than stop at the first.
    int unsolved = 0;
    for (int trial = 0; trial < 10000; ++trial) {
      const MicroArmJoints q = RandomJoints(rng, ik.limits());
      const IkRequest request = RequestFor(k, tool, q);
      const IkResult result = ik.Solve(request);
      if (!result.ok()) {
        if (++unsolved <= 3) {
          ADD_FAILURE() << ArmToolName(tool) << " trial " << trial << ": " << ik.Explain(request, result.failure);
        }
        continue;
      }
      const ToolPose back = k.Tool(tool, result.q_rad);
      worst_m = std::max(worst_m, (back.position_m - request.position_m).norm());
      worst_pointing = std::max(worst_pointing, (back.pointing - request.pointing).norm());
      for (int j = 0; j < 5; ++j) ASSERT_TRUE(ik.limits().joints[j].Contains(result.q_rad[j]));
    }
    EXPECT_EQ(unsolved, 0) << ArmToolName(tool) << ": poses of 10000 with no solution";
    std::printf("%s: worst FK(IK(p)) - p = %.3g m, pointing %.3g over 10000 poses\n", ArmToolName(tool), worst_m,
                worst_pointing);
    EXPECT_LE(worst_m, 1e-9) << ArmToolName(tool);
    EXPECT_LE(worst_pointing, 1e-9) << ArmToolName(tool);
  }
}

TEST(MicroArmIkTest, EveryCandidateReachesTheTarget) {
  const MicroArmKinematics k;
  MicroArmIkLimits wide;
  for (auto& j : wide.joints) j = {-2 * kPi, 2 * kPi};
  const MicroArmIk ik(k, wide);
  std::mt19937 rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    const MicroArmJoints q = RandomJoints(rng, MicroArmIkLimits::Thesis());
    const IkRequest request = RequestFor(k, ArmTool::kGripperScoop, {q[0], q[1], q[2], q[3], q[4]});
    // A vertical pointing lies in both base branches' planes: four solutions.
    IkRequest vertical = request;
    vertical.pointing = -Eigen::Vector3d::UnitZ();
    std::array<IkCandidate, 4> candidates;
    const int count = ik.Candidates(vertical, &candidates);
    if (count == 0) continue;  // this pose's point is not reachable pointing down
    int forward = 0, up = 0;
    for (int i = 0; i < count; ++i) {
      const ToolPose back = k.Tool(ArmTool::kGripperScoop, candidates[i].q_rad);
      EXPECT_LT((back.position_m - vertical.position_m).norm(), 1e-9);
      EXPECT_LT((back.pointing - vertical.pointing).norm(), 1e-9);
      forward += candidates[i].reaching_forward;
      up += candidates[i].elbow_up;
    }
    if (count == 4) {
      EXPECT_EQ(forward, 2);
      EXPECT_EQ(up, 2);
    }
  }
}

TEST(MicroArmIkTest, SelectsTheThesisElbowAndForwardBaseBranch) {
  const MicroArmKinematics k;
  MicroArmIkLimits wide;
  for (auto& j : wide.joints) j = {-2 * kPi, 2 * kPi};
  const MicroArmIk ik(k, wide);
  // Scoop down over the ground ahead: all four solutions exist within wide limits.
  IkRequest r;
  r.position_m = {0.0, 0.45, -0.20};
  std::array<IkCandidate, 4> candidates;
  ASSERT_EQ(ik.Candidates(r, &candidates), 4);
  const IkResult chosen = ik.Solve(r);
  ASSERT_TRUE(chosen.ok());
  EXPECT_GT(chosen.q_rad[2], 0.0);  // elbow up (A.16's theta3 in [0, pi])
  EXPECT_GT(chosen.q_rad[0], 0.0);  // A.4's theta1, in [0, pi]
  EXPECT_LT(chosen.q_rad[0], kPi);
  // Limits decide before the preference: forbid the elbow-up branch and elbow-down is taken.
  MicroArmIkLimits no_up = wide;
  no_up.joints[2] = {-kPi, -1e-3};
  const IkResult down = MicroArmIk(k, no_up).Solve(r);
  ASSERT_TRUE(down.ok());
  EXPECT_LT(down.q_rad[2], 0.0);
  EXPECT_LT((k.Tool(ArmTool::kGripperScoop, down.q_rad).position_m - r.position_m).norm(), 1e-9);
}

TEST(MicroArmIkTest, DefaultPointingDownMeansEachToolWorksDownwards) {
  const MicroArmKinematics k;
  const MicroArmIk ik(k);
  for (ArmTool tool : {ArmTool::kGripperScoop, ArmTool::kAbrader, ArmTool::kMicroCamera}) {
    IkRequest r;
    r.tool = tool;
    r.position_m = {0.0, 0.50, -0.15};
    const IkResult result = ik.Solve(r);
    ASSERT_TRUE(result.ok()) << ArmToolName(tool) << ": " << ik.Explain(r, result.failure);
    const ToolPose pose = k.Tool(tool, result.q_rad);
    EXPECT_LT((pose.pointing - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12) << ArmToolName(tool);
    EXPECT_LT((pose.position_m - r.position_m).norm(), 1e-12) << ArmToolName(tool);
  }
  // The abrader working down holds x4 up: the appendix's n for it is the opposite of ours.
  IkRequest abrade;
  abrade.tool = ArmTool::kAbrader;
  abrade.position_m = {0.0, 0.50, -0.15};
  const IkResult a = ik.Solve(abrade);
  ASSERT_TRUE(a.ok());
  const Eigen::Vector3d x4 = k.FrameTransforms(a.q_rad)[4].linear().col(0);
  EXPECT_NEAR(x4.z(), 1.0, 1e-12);
}

TEST(MicroArmIkTest, ScoopTipFollowsTheJawOpening) {
  const MicroArmKinematics k;
  const MicroArmIk ik(k);
  IkRequest r;
  r.position_m = {0.0, 0.55, -0.20};
  r.theta5_rad = 60.0 * kDeg;
  const IkResult open = ik.Solve(r);
  ASSERT_TRUE(open.ok());
  EXPECT_NEAR(open.q_rad[4], r.theta5_rad, 0.0);
  EXPECT_LT((k.Tool(ArmTool::kGripperScoop, open.q_rad).position_m - r.position_m).norm(), 1e-12);
  r.theta5_rad = 0.0;
  const IkResult closed = ik.Solve(r);
  ASSERT_TRUE(closed.ok());
  EXPECT_GT(std::abs(closed.q_rad[1] - open.q_rad[1]) + std::abs(closed.q_rad[2] - open.q_rad[2]), 1e-3);
}

TEST(MicroArmIkTest, UnreachableTargetsSayWhy) {
  const MicroArmKinematics k;
  const MicroArmIk ik(k);
  struct Case {
    Eigen::Vector3d p;
    Eigen::Vector3d n;
    IkFailure failure;
    const char* says;
  };
  const Case cases[] = {
      {{0.0, 1.2, 0.0}, {0, 0, -1}, IkFailure::kTooFar, "out of reach"},
      {{0.05, 0.05, 0.0}, {0, 0, -1}, IkFailure::kInsideBaseOffset, "lateral offset"},
      {{0.0, 0.20, -0.11}, {1, 0, 0}, IkFailure::kPointingOutOfPlane, "plane"},
      // Behind the mount: theta1 would be near -90 deg (A.4) or the arm folded back (A.5).
      {{0.0, -0.45, -0.15}, {0, 0, -1}, IkFailure::kJointLimits, "theta1"},
      {{NAN, 0.4, 0.0}, {0, 0, -1}, IkFailure::kNotFinite, "finite"},
      {{0.0, 0.4, 0.0}, {0, 0, 0}, IkFailure::kBadPointing, "zero"},
  };
  for (const Case& c : cases) {
    IkRequest r;
    r.position_m = c.p;
    r.pointing = c.n;
    const IkResult result = ik.Solve(r);
    EXPECT_EQ(result.failure, c.failure) << c.p.transpose() << ": " << IkFailureName(result.failure);
    const std::string why = ik.Explain(r, result.failure);
    EXPECT_NE(why.find(c.says), std::string::npos) << why;
  }
  // Too close: A.4's wrist would sit on the shoulder axis. Only A.5's folded-back solutions are
  // left, and they are outside theta2's range: an error about limits, not a clamp.
  IkRequest close;
  const auto& c = k.constants();
  // theta1 = 90 deg puts x1 along +y0 and the plane at x0 = -D; the shoulder is at y0 = A1.
  close.position_m = {-(c.d2_m + c.d3_m + c.d4_m), c.a1_m, -(c.a4_m + c.l5_m)};
  std::array<IkCandidate, 4> candidates;
  const int count = ik.Candidates(close, &candidates);
  ASSERT_EQ(count, 2);
  for (int i = 0; i < count; ++i) EXPECT_FALSE(candidates[i].reaching_forward);
  EXPECT_EQ(ik.Solve(close).failure, IkFailure::kJointLimits);
}

TEST(MicroArmIkTest, OutsideTheLimitsIsAnErrorNotAClamp) {
  const MicroArmKinematics k;
  MicroArmIkLimits tight = MicroArmIkLimits::Thesis();
  tight.joints[3] = {-10 * kDeg, 10 * kDeg};  // the wrist can barely pitch
  const MicroArmIk ik(k, tight);
  IkRequest r;
  r.position_m = {0.0, 0.45, -0.20};
  const IkResult result = ik.Solve(r);
  EXPECT_EQ(result.failure, IkFailure::kJointLimits);
  EXPECT_NE(ik.Explain(r, result.failure).find("theta4"), std::string::npos) << ik.Explain(r, result.failure);
}

TEST(MicroArmIkTest, ParsesToolNames) {
  ArmTool tool;
  ASSERT_TRUE(ParseArmTool("camera", &tool));
  EXPECT_EQ(tool, ArmTool::kMicroCamera);
  ASSERT_TRUE(ParseArmTool("abrader", &tool));
  EXPECT_EQ(tool, ArmTool::kAbrader);
  ASSERT_TRUE(ParseArmTool("scoop", &tool));
  EXPECT_EQ(tool, ArmTool::kGripperScoop);
  EXPECT_FALSE(ParseArmTool("drill", &tool));
}

}  // namespace
}  // namespace rover
