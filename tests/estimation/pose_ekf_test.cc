// The thesis's EKF (3.3.2-3.3.4): one step against a hand-worked example, the chi-square gate,
// the covariance's symmetry and definiteness over 10^4 random steps, and the estimator carrying on
// by dead reckoning when registration has nothing to work with.
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "rover_server/estimation/estimation_options.h"
#include "rover_server/estimation/pose_ekf.h"
#include "rover_server/estimation/pose_estimator.h"

namespace rover {
namespace {

proto::EkfOptions HandOptions() {
  proto::EkfOptions o = DefaultEkfOptions();
  o.set_sigma_along_per_m(0.1);
  o.set_sigma_across_per_m(0.05);
  o.set_sigma_heading_rad_per_m(0.02);
  o.set_sigma_turn_rad_per_rad(0.1);
  o.set_sigma_floor_m(0.0);
  o.set_sigma_floor_rad(0.0);
  o.set_initial_sigma_m(0.0);
  o.set_initial_sigma_rad(0.0);
  o.set_gain_x(2.0);
  o.set_gain_y(2.0);
  o.set_gain_phi(2.0);
  o.set_measurement(proto::VISION_THESIS);
  return o;
}

bool SymmetricPositiveDefinite(const Eigen::Matrix3d& p) {
  if (!p.allFinite() || (p - p.transpose()).norm() > 1e-12 * std::max(1.0, p.norm())) return false;
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(p).eigenvalues()(0) > 0.0;
}

TEST(PoseEkfTest, OneDriveAndVisionUpdateMatchTheHandWorkedExample) {
  // Start at the origin facing +x with zero covariance; drive 0.2 m.
  // Q (body = world here) = diag((0.1*0.2)^2, (0.05*0.2)^2, (0.02*0.2)^2) = diag(4e-4, 1e-4, 1.6e-5);
  // F = I + [0 0 0; 0 0 0.2; 0 0 0] leaves P0 = 0 at 0, so P- = Q.
  // Vision says the rover moved 0.16 m, 0.01 m left, 0.02 rad: z = (0.16, 0.01, 0.02).
  // R = G^2 Q = 4Q, so K = Q (Q + 4Q)^-1 = I/5 and x+ = 0.2 - 0.04/5, 0.01/5, 0.02/5;
  // P+ (Joseph) = (4/5)^2 Q + (1/5)^2 4Q = 0.8 Q.
  PoseEkf ekf(HandOptions(), {});
  ekf.PredictForward(0.2);
  EXPECT_NEAR(ekf.pose().x_m, 0.2, 1e-12);
  EXPECT_NEAR(ekf.covariance()(0, 0), 4e-4, 1e-15);
  EXPECT_NEAR(ekf.covariance()(1, 1), 1e-4, 1e-15);
  EXPECT_NEAR(ekf.covariance()(2, 2), 1.6e-5, 1e-15);
  const PoseEkf::UpdateOutcome outcome = ekf.UpdateVision({0.16, 0.01, 0.02}, Eigen::Matrix3d::Zero());
  ASSERT_TRUE(outcome.accepted);
  EXPECT_NEAR(ekf.pose().x_m, 0.192, 1e-12);
  EXPECT_NEAR(ekf.pose().y_m, 0.002, 1e-12);
  EXPECT_NEAR(ekf.pose().yaw_rad, 0.004, 1e-12);
  EXPECT_NEAR(ekf.covariance()(0, 0), 0.8 * 4e-4, 1e-15);
  EXPECT_NEAR(ekf.covariance()(1, 1), 0.8 * 1e-4, 1e-15);
  EXPECT_NEAR(ekf.covariance()(2, 2), 0.8 * 1.6e-5, 1e-15);
  // The innovation's chi-square: y = (-0.04, 0.01, 0.02), S = 5Q.
  EXPECT_NEAR(outcome.chi2, 0.04 * 0.04 / 2e-3 + 0.01 * 0.01 / 5e-4 + 0.02 * 0.02 / 8e-5, 1e-9);
}

TEST(PoseEkfTest, TurnInPlaceChangesOnlyTheHeadingAndItsVariance) {
  PoseEkf ekf(HandOptions(), {1.0, 2.0, 0.5});
  ekf.PredictTurn(DegToRad(10));
  EXPECT_DOUBLE_EQ(ekf.pose().x_m, 1.0);
  EXPECT_DOUBLE_EQ(ekf.pose().y_m, 2.0);
  EXPECT_NEAR(ekf.pose().yaw_rad, 0.5 + DegToRad(10), 1e-12);
  EXPECT_NEAR(ekf.covariance()(2, 2), std::pow(0.1 * DegToRad(10), 2), 1e-15);
  EXPECT_NEAR(ekf.covariance()(0, 0), 0.0, 1e-15);
}

TEST(PoseEkfTest, ChiSquareGateRefusesAnOutlierAndLeavesTheStateAlone) {
  for (proto::VisionMeasurement m : {proto::VISION_THESIS, proto::VISION_RELATIVE_COVARIANCE}) {
    proto::EkfOptions options = DefaultEkfOptions();
    options.set_measurement(m);
    PoseEkf ekf(options, {});
    ekf.PredictForward(0.2);
    const Pose2 before = ekf.pose();
    const Eigen::Matrix3d p_before = ekf.covariance();
    const Eigen::Matrix3d r = Eigen::Vector3d(1e-4, 1e-4, 1e-5).asDiagonal();
    // A registration claiming 1 m sideways after a 20 cm drive.
    const PoseEkf::UpdateOutcome outcome = ekf.UpdateVision({0.2, 1.0, 0.0}, r);
    EXPECT_FALSE(outcome.accepted) << m;
    EXPECT_GT(outcome.chi2, options.chi2_gate());
    EXPECT_DOUBLE_EQ(ekf.pose().y_m, before.y_m);
    EXPECT_TRUE(ekf.covariance().isApprox(p_before));
    // The next, sane measurement is still taken.
    ekf.PredictForward(0.2);
    EXPECT_TRUE(ekf.UpdateVision({0.17, 0.0, 0.0}, r).accepted) << m;
  }
}

TEST(PoseEkfTest, RelativeMeasurementTrustsTheMoreCertainIncrement) {
  proto::EkfOptions options = DefaultEkfOptions();
  options.set_measurement(proto::VISION_RELATIVE_COVARIANCE);
  PoseEkf ekf(options, {});
  ekf.PredictForward(0.2);  // along sigma 0.25 * 0.2 + 0.01 = 6 cm
  const Eigen::Matrix3d tight = Eigen::Vector3d(1e-6, 1e-6, 1e-8).asDiagonal();
  ASSERT_TRUE(ekf.UpdateVision({0.16, 0.0, 0.0}, tight).accepted);
  EXPECT_NEAR(ekf.pose().x_m, 0.16, 1e-3);
  EXPECT_LT(ekf.covariance()(0, 0), 2e-6);
}

TEST(PoseEkfTest, CovarianceStaysSymmetricPositiveDefiniteOverTenThousandRandomSteps) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  for (proto::VisionMeasurement m : {proto::VISION_THESIS, proto::VISION_RELATIVE_COVARIANCE}) {
    proto::EkfOptions options = DefaultEkfOptions();
    options.set_measurement(m);
    PoseEkf ekf(options, {});
    int accepted = 0;
    for (int step = 0; step < 10000; ++step) {
      const double r = u(rng);
      if (r < 0.45) {
        ekf.PredictForward(u(rng) < 0.9 ? 0.2 : -0.2);
      } else if (r < 0.8) {
        ekf.PredictTurn(DegToRad(u(rng) < 0.5 ? 10.0 : -10.0));
      } else {
        const Eigen::Vector3d predicted = ekf.PredictedIncrement();
        const Eigen::Vector3d z = predicted + Eigen::Vector3d(0.02 * n(rng), 0.02 * n(rng), 0.01 * n(rng));
        const Eigen::Vector3d sigma(1e-3 + 0.02 * u(rng), 1e-3 + 0.02 * u(rng), 1e-4 + 0.01 * u(rng));
        accepted += ekf.UpdateVision(z, sigma.cwiseProduct(sigma).asDiagonal()).accepted;
      }
      ASSERT_TRUE(SymmetricPositiveDefinite(ekf.covariance())) << "step " << step << " " << m << "\n" << ekf.covariance();
      ASSERT_TRUE(ekf.pose().IsFinite());
    }
    EXPECT_GT(accepted, 1000) << m;
  }
}

TEST(PoseEstimatorTest, WithNothingToRegisterItCarriesOnByDeadReckoningWithAGrowingCovariance) {
  PoseEstimator estimator(DefaultEstimationOptions(), {1.0, 1.0, 0.0});
  const float nan = std::numeric_limits<float>::quiet_NaN();
  estimator.ApplyTerrainMap({});
  double previous_trace = estimator.covariance().trace();
  for (int i = 0; i < 20; ++i) {
    estimator.ApplyOdometry(0.2, 0.0);
    // An empty map, a map of NaNs, a tiny map: refused each time.
    const PoseEstimator::VisionStep step =
        estimator.ApplyTerrainMap(i % 3 == 0 ? std::vector<Eigen::Vector3f>{}
                                  : i % 3 == 1 ? std::vector<Eigen::Vector3f>(50, Eigen::Vector3f(nan, nan, nan))
                                               : std::vector<Eigen::Vector3f>{{1, 0, 0}, {1, 1, 0}});
    EXPECT_TRUE(step.registered);
    EXPECT_FALSE(step.fused);
    EXPECT_FALSE(step.summary.empty());
    EXPECT_TRUE(estimator.estimate().IsFinite());
    EXPECT_GT(estimator.covariance().trace(), previous_trace);
    previous_trace = estimator.covariance().trace();
  }
  EXPECT_NEAR(estimator.estimate().x_m, 1.0 + 20 * 0.2, 1e-9);
  EXPECT_NEAR(estimator.dead_reckoned().x_m, 1.0 + 20 * 0.2, 1e-9);
  EXPECT_EQ(estimator.accepted(), 0);
  EXPECT_EQ(estimator.refused(), 20);
  // Non-finite odometry is ignored rather than poisoning the state.
  estimator.ApplyOdometry(std::numeric_limits<double>::quiet_NaN(), 0.0);
  EXPECT_TRUE(estimator.estimate().IsFinite());
}

TEST(EstimationOptionsTest, DefaultsValidateAndBadValuesAreNamed) {
  EXPECT_TRUE(ValidateEstimationOptions(DefaultEstimationOptions()).ok());
  proto::EstimationOptions bad = DefaultEstimationOptions();
  bad.mutable_ekf()->set_gain_x(-1.0);
  const Status s = ValidateEstimationOptions(bad);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("gain_x"), std::string::npos);
  bad = DefaultEstimationOptions();
  bad.mutable_registration()->set_min_pairs(1);
  EXPECT_FALSE(ValidateEstimationOptions(bad).ok());
}

}  // namespace
}  // namespace rover
