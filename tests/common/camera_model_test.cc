#include "common/camera/camera_model.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace rover {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The simulated navigation lens: 120 deg across 512 px, strong barrel, slightly decentred.
CameraModel NavigationLens() {
  DistortionCoefficients d;
  d.k1 = -0.20;
  d.k2 = 0.021;
  d.p1 = 2e-4;
  d.p2 = -1.5e-4;
  StatusOr<CameraModel> camera = CameraModel::FromHorizontalFov(512, 486, 120.0, d, 3.0, -2.0);
  EXPECT_TRUE(camera.ok()) << camera.status().message();
  return *camera;
}

// Every pixel centre plus the outer edges and corners of the image.
double WorstRoundTripErrorPx(const CameraModel& camera) {
  std::vector<double> us, vs;
  for (int u = 0; u < camera.width(); ++u) us.push_back(u);
  for (int v = 0; v < camera.height(); ++v) vs.push_back(v);
  us.push_back(-0.5);
  us.push_back(camera.width() - 0.5);
  vs.push_back(-0.5);
  vs.push_back(camera.height() - 0.5);
  double worst = 0.0;
  for (double v : vs) {
    for (double u : us) {
      const Eigen::Vector2d pixel(u, v);
      const Eigen::Vector3d ray = camera.Unproject(pixel);
      worst = std::max(worst, (camera.Project(ray * 2.7) - pixel).norm());
    }
  }
  return worst;
}

TEST(CameraModelTest, ProjectUnprojectRoundTripBelowMicroPixelEverywhereFullRes) {
  EXPECT_LT(WorstRoundTripErrorPx(NavigationLens()), 1e-6);
}

TEST(CameraModelTest, ProjectUnprojectRoundTripBelowMicroPixelEverywhereSubsampled) {
  const CameraModel half = NavigationLens().Scaled(0.5);
  EXPECT_EQ(half.width(), 256);
  EXPECT_EQ(half.height(), 243);
  EXPECT_LT(WorstRoundTripErrorPx(half), 1e-6);
}

TEST(CameraModelTest, ProjectMatchesOpenCvProjectPoints) {
  const CameraModel camera = NavigationLens();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> lateral(-2.0, 2.0), depth(0.2, 5.0);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 500; ++i) points.emplace_back(lateral(rng), lateral(rng), depth(rng));
  const auto& d = camera.distortion();
  const cv::Mat k = (cv::Mat_<double>(3, 3) << camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, dist, expected);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d pixel = camera.Project({points[i].x, points[i].y, points[i].z});
    EXPECT_NEAR(pixel.x(), expected[i].x, 1e-9);
    EXPECT_NEAR(pixel.y(), expected[i].y, 1e-9);
  }
}

TEST(CameraModelTest, DistortJacobianMatchesFiniteDifferences) {
  const CameraModel camera = NavigationLens();
  for (const Eigen::Vector2d& xy :
       {Eigen::Vector2d(0.3, -0.2), Eigen::Vector2d(1.5, 0.9), Eigen::Vector2d(-2.0, 1.4)}) {
    Eigen::Matrix2d jacobian;
    camera.Distort(xy, &jacobian);
    constexpr double kH = 1e-6;
    for (int c = 0; c < 2; ++c) {
      Eigen::Vector2d step = Eigen::Vector2d::Zero();
      step[c] = kH;
      const Eigen::Vector2d numeric = (camera.Distort(xy + step) - camera.Distort(xy - step)) / (2 * kH);
      EXPECT_NEAR(jacobian(0, c), numeric.x(), 1e-7);
      EXPECT_NEAR(jacobian(1, c), numeric.y(), 1e-7);
    }
  }
}

// OpenCV's rational model (8 coefficients), as a rational-model calibration writes it: the same
// pixels as cv::projectPoints, an exact Jacobian, and Unproject inverting Project.
TEST(CameraModelTest, RationalModelMatchesOpenCvAndRoundTrips) {
  DistortionCoefficients d;
  d.k1 = 0.8;
  d.k2 = 0.1;
  d.p1 = 1e-4;
  d.p2 = -2e-4;
  d.k3 = 0.002;
  d.k4 = 1.05;
  d.k5 = 0.3;
  d.k6 = 0.01;
  ASSERT_TRUE(d.rational());
  const CameraModel camera(640, 480, 300.0, 301.0, 322.0, 238.0, d);
  ASSERT_TRUE(camera.ValidateInvertible().ok()) << camera.ValidateInvertible().message();
  EXPECT_LT(WorstRoundTripErrorPx(camera), 1e-6);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> lateral(-1.5, 1.5), depth(0.5, 3.0);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 300; ++i) points.emplace_back(lateral(rng), lateral(rng), depth(rng));
  const cv::Mat k = (cv::Mat_<double>(3, 3) << camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
  const cv::Mat dist = (cv::Mat_<double>(1, 8) << d.k1, d.k2, d.p1, d.p2, d.k3, d.k4, d.k5, d.k6);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, dist, expected);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d pixel = camera.Project({points[i].x, points[i].y, points[i].z});
    EXPECT_NEAR(pixel.x(), expected[i].x, 1e-9);
    EXPECT_NEAR(pixel.y(), expected[i].y, 1e-9);
  }
  const Eigen::Vector2d xy(0.7, -0.4);
  Eigen::Matrix2d jacobian;
  camera.Distort(xy, &jacobian);
  constexpr double kH = 1e-6;
  for (int c = 0; c < 2; ++c) {
    Eigen::Vector2d step = Eigen::Vector2d::Zero();
    step[c] = kH;
    const Eigen::Vector2d numeric = (camera.Distort(xy + step) - camera.Distort(xy - step)) / (2 * kH);
    EXPECT_NEAR(jacobian(0, c), numeric.x(), 1e-7);
    EXPECT_NEAR(jacobian(1, c), numeric.y(), 1e-7);
  }
}

TEST(CameraModelTest, HorizontalFovSpansTheCentreRowEdges) {
  DistortionCoefficients d;
  d.k1 = -0.2;
  d.k2 = 0.021;
  StatusOr<CameraModel> camera = CameraModel::FromHorizontalFov(512, 486, 120.0, d);
  ASSERT_TRUE(camera.ok());
  const Eigen::Vector3d left = camera->Unproject({-0.5, camera->cy()}).normalized();
  const Eigen::Vector3d right = camera->Unproject({511.5, camera->cy()}).normalized();
  EXPECT_NEAR(std::acos(left.dot(right)) * 180.0 / kPi, 120.0, 1e-6);
}

TEST(CameraModelTest, ScaledKeepsPixelCentreConvention) {
  const CameraModel full = NavigationLens();
  const CameraModel half = full.Scaled(0.5);
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.1, 0.2, 1.0), Eigen::Vector3d(-0.9, 0.5, 0.7)}) {
    const Eigen::Vector2d u_full = full.Project(p);
    const Eigen::Vector2d u_half = half.Project(p);
    EXPECT_NEAR(u_half.x(), (u_full.x() + 0.5) * 0.5 - 0.5, 1e-9);
    EXPECT_NEAR(u_half.y(), (u_full.y() + 0.5) * 0.5 - 0.5, 1e-9);
  }
}

TEST(CameraModelTest, FoldingLensIsRejected) {
  DistortionCoefficients d;
  d.k1 = -0.4;  // r (1 - 0.4 r^2) peaks at 42 deg off axis, inside a 120 deg field of view
  EXPECT_FALSE(CameraModel::FromHorizontalFov(512, 486, 120.0, d).ok());
  const CameraModel folded(512, 486, 150.0, 150.0, 255.5, 242.5, d);
  EXPECT_FALSE(folded.ValidateInvertible().ok());
  EXPECT_TRUE(NavigationLens().ValidateInvertible().ok());
}

}  // namespace
}  // namespace rover
