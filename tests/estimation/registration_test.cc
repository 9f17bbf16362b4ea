// Zhang's registration (thesis 3.3.1): the dual-quaternion solution against SVD (Umeyama), the
// adaptive threshold's four cases, convergence on terrain-like clouds, and refusals.
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "common/geometry/pose2.h"
#include "rover_server/estimation/correspondence_registration.h"
#include "rover_server/estimation/dual_quaternion_solver.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/estimation/icp_registration.h"
#include "tests/support/terrain_cloud.h"

namespace rover {
namespace {

double RotationErrorDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return RadToDeg(Eigen::AngleAxisd(a.transpose() * b).angle());
}

Eigen::Isometry3d Motion(double x, double y, double z, double yaw_deg, double roll_deg = 0.0) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(DegToRad(yaw_deg), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(DegToRad(roll_deg), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

using testing::TerrainCloud;

std::vector<Eigen::Vector3f> Transformed(const std::vector<Eigen::Vector3f>& cloud, const Eigen::Isometry3d& t,
                                         double noise_m = 0.0, std::uint32_t seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Eigen::Vector3f> out;
  for (const Eigen::Vector3f& p : cloud) {
    const Eigen::Vector3d q = t * p.cast<double>() + noise_m * Eigen::Vector3d(n(rng), n(rng), n(rng));
    out.push_back(q.cast<float>());
  }
  return out;
}

TEST(DualQuaternionTest, MatchesUmeyamaOnNoisyWeightedPairs) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Isometry3d truth = Motion(n(rng), n(rng), n(rng), 90 * n(rng), 30 * n(rng));
    std::vector<Eigen::Vector3d> a, b;
    Eigen::Matrix3Xd ma(3, 40), mb(3, 40);
    for (int i = 0; i < 40; ++i) {
      const Eigen::Vector3d p(n(rng), n(rng), n(rng));
      const Eigen::Vector3d q = truth * p + 0.01 * Eigen::Vector3d(n(rng), n(rng), n(rng));
      a.push_back(p);
      b.push_back(q);
      ma.col(i) = p;
      mb.col(i) = q;
    }
    RigidMotion motion;
    ASSERT_TRUE(SolveRigidMotionDualQuaternion(a, b, {}, &motion));
    const Eigen::Matrix4d svd = Eigen::umeyama(ma, mb, false);
    EXPECT_LT(RotationErrorDeg(motion.R, svd.topLeftCorner<3, 3>()), 1e-6) << trial;
    EXPECT_LT((motion.T - svd.topRightCorner<3, 1>()).norm(), 1e-9) << trial;
    EXPECT_NEAR(motion.R.determinant(), 1.0, 1e-9);
  }
}

TEST(DualQuaternionTest, WeightsPullTheSolutionTowardsHeavyPairs) {
  // Two exact pairs sets disagreeing: the weighted solution follows the heavier one.
  std::vector<Eigen::Vector3d> a = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::vector<Eigen::Vector3d> b = a;
  for (auto& p : b) p += Eigen::Vector3d(0.1, 0, 0);
  b[3] += Eigen::Vector3d(0.5, 0, 0);  // an outlier
  RigidMotion light, heavy;
  ASSERT_TRUE(SolveRigidMotionDualQuaternion(a, b, {1, 1, 1, 1e-6}, &light));
  ASSERT_TRUE(SolveRigidMotionDualQuaternion(a, b, {1, 1, 1, 1}, &heavy));
  EXPECT_LT((light.T - Eigen::Vector3d(0.1, 0, 0)).norm(), 1e-4);
  EXPECT_GT((heavy.T - Eigen::Vector3d(0.1, 0, 0)).norm(), 0.05);
}

TEST(DualQuaternionTest, CollinearOrTooFewPairsAreNoSolution) {
  RigidMotion motion;
  EXPECT_FALSE(SolveRigidMotionDualQuaternion({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}}, {}, &motion));
  EXPECT_FALSE(SolveRigidMotionDualQuaternion({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {},
                                              &motion));
  EXPECT_FALSE(SolveRigidMotionDualQuaternion({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}},
                                              {0, 0, 0}, &motion));
}

TEST(AdaptiveThresholdTest, FourCasesOfThesis331) {
  const double D = 0.01, xi = 0.5;
  EXPECT_DOUBLE_EQ(AdaptiveMaxDistance(0.005, 0.002, D, xi), 0.005 + 3 * 0.002);  // mu < D
  EXPECT_DOUBLE_EQ(AdaptiveMaxDistance(0.02, 0.002, D, xi), 0.02 + 2 * 0.002);    // mu < 3D
  EXPECT_DOUBLE_EQ(AdaptiveMaxDistance(0.05, 0.002, D, xi), 0.05 + 0.002);        // mu < 6D
  EXPECT_DOUBLE_EQ(AdaptiveMaxDistance(0.07, 0.002, D, xi), xi);                  // otherwise xi
}

TEST(AdaptiveThresholdTest, XiIsTheValleyAfterTheFirstPeak) {
  // A peak of good matches near 1 cm, a valley, then a far cluster of wrong ones near 8 cm.
  std::vector<double> d;
  for (int i = 0; i < 50; ++i) d.push_back(0.008 + 0.0001 * i);
  for (int i = 0; i < 30; ++i) d.push_back(0.075 + 0.0002 * i);
  const double xi = HistogramValley(d, 0.1, 20);
  EXPECT_GT(xi, 0.013);
  EXPECT_LT(xi, 0.075);
}

TEST(IcpRegistrationTest, ThesisCaseTenDegreesApartRecoversTheMotion) {
  // Figs. 3.12-3.14: two maps of one scene, the rover turned a nominal 10 deg (measured 8.26);
  // the initial guess is the commanded 10 deg.
  const std::vector<Eigen::Vector3f> target = TerrainCloud(700, 1);
  const Eigen::Isometry3d truth = Motion(0.01, -0.005, 0.002, 8.26, 0.5);
  // Source points are the target seen from the moved rover: p_target = truth * p_source.
  const std::vector<Eigen::Vector3f> source = Transformed(target, truth.inverse(), 0.0);
  for (proto::ErrorMetric metric : {proto::POINT_TO_POINT, proto::POINT_TO_PLANE}) {
    proto::RegistrationOptions options = DefaultRegistrationOptions();
    options.set_metric(metric);
    options.set_max_iterations(100);
    IcpRegistration registration(options, target);
    const RegistrationResult r = registration.Register(source, Motion(0, 0, 0, 10.0));
    ASSERT_TRUE(r.accepted) << r.refusal;
    EXPECT_LT(RotationErrorDeg(r.motion.R, truth.linear()), 0.3) << metric;
    EXPECT_LT((r.motion.T - truth.translation()).norm(), 0.01) << metric;
    EXPECT_NEAR(RadToDeg(PlanarMotion(r.motion)(2)), 8.26, 0.3);
  }
}

TEST(IcpRegistrationTest, DifferentlySampledNoisyMapsRegisterWithinACentimetre) {
  // Two maps sample the same ground at different points with 3 mm noise: point-to-plane holds the
  // thesis case's bounds (0.3 deg, 1 cm).
  const std::vector<Eigen::Vector3f> target = TerrainCloud(3000, 2);
  const Eigen::Isometry3d truth = Motion(0.15, 0.02, 0.0, 3.0);
  const std::vector<Eigen::Vector3f> source = Transformed(TerrainCloud(3000, 3), truth.inverse(), 0.003);
  proto::RegistrationOptions options = DefaultRegistrationOptions();
  options.set_metric(proto::POINT_TO_PLANE);
  IcpRegistration registration(options, target);
  const RegistrationResult r = registration.Register(source, Motion(0.2, 0, 0, 0));
  ASSERT_TRUE(r.accepted) << r.refusal;
  EXPECT_LT(RotationErrorDeg(r.motion.R, truth.linear()), 0.3);
  EXPECT_LT((r.motion.T - truth.translation()).norm(), 0.01);
  EXPECT_TRUE(r.converged);
  EXPECT_GT(r.pairs, 2000);
}

TEST(IcpRegistrationTest, AFeaturelessPlainIsRefusedNotRegistered) {
  // Thesis 5.3.5: flat ground constrains height, roll and pitch and nothing else.
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector3f> plain, moved;
  for (int i = 0; i < 800; ++i) plain.emplace_back(1.0 + u(rng), u(rng), 0.0f);
  for (int i = 0; i < 800; ++i) moved.emplace_back(1.0 + u(rng), u(rng), 0.0f);
  proto::RegistrationOptions options = DefaultRegistrationOptions();
  options.set_metric(proto::POINT_TO_PLANE);
  options.set_min_information(0.01);
  IcpRegistration registration(options, plain);
  const RegistrationResult r = registration.Register(moved, Motion(0.2, 0, 0, 0));
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.refusal.find("too few directions"), std::string::npos) << r.refusal;
  EXPECT_LT(r.min_information, 1e-4);
}

TEST(IcpRegistrationTest, EmptyTinyAndNanInputsAreRefusedWithAReason) {
  const std::vector<Eigen::Vector3f> target = TerrainCloud(500, 5);
  IcpRegistration registration(DefaultRegistrationOptions(), target);
  EXPECT_FALSE(registration.Register({}, Eigen::Isometry3d::Identity()).accepted);
  const RegistrationResult tiny = registration.Register({{1, 0, 0}, {1, 1, 0}}, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(tiny.accepted);
  EXPECT_NE(tiny.refusal.find("too few points"), std::string::npos);
  // NaN points are dropped; the rest still registers.
  std::vector<Eigen::Vector3f> with_nan = target;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < 50; ++i) with_nan[i * 7] = Eigen::Vector3f(nan, 0, nan);
  const RegistrationResult r = registration.Register(with_nan, Eigen::Isometry3d::Identity());
  EXPECT_TRUE(r.accepted) << r.refusal;
  EXPECT_TRUE(r.motion.R.allFinite() && r.motion.T.allFinite());
  Eigen::Isometry3d bad_guess = Eigen::Isometry3d::Identity();
  bad_guess.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(registration.Register(target, bad_guess).accepted);
  IcpRegistration empty_target(DefaultRegistrationOptions(), {});
  EXPECT_FALSE(empty_target.Register(target, Eigen::Isometry3d::Identity()).accepted);
}

TEST(IcpRegistrationTest, AWildInitialGuessIsRefusedRatherThanFused) {
  const std::vector<Eigen::Vector3f> target = TerrainCloud(700, 6);
  const std::vector<Eigen::Vector3f> source = Transformed(target, Motion(0.2, 0, 0, 0).inverse());
  IcpRegistration registration(DefaultRegistrationOptions(), target);
  const RegistrationResult r = registration.Register(source, Motion(-1.5, 2.0, 0.0, 120.0));
  EXPECT_FALSE(r.accepted);
  EXPECT_FALSE(r.refusal.empty());
  EXPECT_TRUE(r.motion.R.allFinite() && r.motion.T.allFinite());
}

TEST(CorrespondenceRegistrationTest, RansacKeepsTheAgreeingPairsAndRecoversTheMotion) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Isometry3d truth = Motion(0.16, 0.01, 0.0, 2.0);
  std::vector<Eigen::Vector3f> source, target;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d p(1.0 + 0.5 * u(rng), u(rng), 0.05 * u(rng));
    source.push_back(p.cast<float>());
    Eigen::Vector3d q = truth * p;
    if (i % 4 == 0) q += Eigen::Vector3d(0.3 * u(rng), 0.3 * u(rng) + 0.2, 0.1);  // a bad track
    target.push_back(q.cast<float>());
  }
  const RegistrationResult r = RegisterCorrespondences(source, target, DefaultEstimationOptions().correspondences());
  ASSERT_TRUE(r.accepted) << r.refusal;
  EXPECT_GE(r.pairs, 74);
  EXPECT_LE(r.pairs, 76);
  EXPECT_LT(RotationErrorDeg(r.motion.R, truth.linear()), 0.01);
  EXPECT_LT((r.motion.T - truth.translation()).norm(), 1e-3);
  // Too few tracks: refused.
  const RegistrationResult few = RegisterCorrespondences({source.begin(), source.begin() + 5},
                                                         {target.begin(), target.begin() + 5},
                                                         DefaultEstimationOptions().correspondences());
  EXPECT_FALSE(few.accepted);
}

}  // namespace
}  // namespace rover
