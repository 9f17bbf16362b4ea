#include "rover_server/sim/calibration_targets.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "rover_server/sim/stereo_renderer.h"

namespace rover {
namespace {

StereoRig SubsampledRig() {
  StatusOr<StereoRig> rig = MakeSimStereoRig(DefaultSimStereoOptions());
  EXPECT_TRUE(rig.ok());
  return rig->Scaled(0.5);
}

std::vector<cv::Point2f> ProjectAll(const CameraModel& camera, const Eigen::Isometry3d& T_cam_target,
                                    const std::vector<Eigen::Vector3d>& points) {
  std::vector<cv::Point2f> out;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector2d px = camera.Project(T_cam_target * p);
    out.emplace_back(static_cast<float>(px.x()), static_cast<float>(px.y()));
  }
  return out;
}

bool AllInside(const CameraModel& camera, const std::vector<cv::Point2f>& px, double margin) {
  for (const cv::Point2f& p : px) {
    if (p.x < margin || p.y < margin || p.x > camera.width() - 1 - margin || p.y > camera.height() - 1 - margin) {
      return false;
    }
  }
  return true;
}

// A board of 4 cm squares: at 256 x 243 through a 120 deg lens, 3 cm squares are too few pixels
// for findChessboardCorners in the compressed periphery.
ChessboardTarget Board() {
  ChessboardTarget board;
  board.square_m = 0.04;
  return board;
}

// Seeded board poses spread over the field of view (the periphery is where the distortion is
// observable), 0.3-0.45 m away and tilted up to 30 deg, kept only if both cameras see every corner.
std::vector<Eigen::Isometry3d> BoardPoses(const StereoRig& rig, const ChessboardTarget& board, int count) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> az(-0.75, 0.75), el(-0.55, 0.55), dist(0.3, 0.45), tilt(-0.5, 0.5);
  const Eigen::Vector3d centre_target(0.5 * (board.inner_cols - 1) * board.square_m,
                                      0.5 * (board.inner_rows - 1) * board.square_m, 0.0);
  const std::vector<Eigen::Vector3d> corners = ChessboardCornersTarget(board);
  std::vector<Eigen::Isometry3d> poses;
  for (int tries = 0; tries < 5000 && static_cast<int>(poses.size()) < count; ++tries) {
    const double a = az(rng), e = el(rng);
    const Eigen::Vector3d dir(std::sin(a) * std::cos(e), std::sin(e), std::cos(a) * std::cos(e));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    // Facing the camera (target z away from it), turned towards it and tilted.
    T.linear() = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-e, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(0.5 * tilt(rng), Eigen::Vector3d::UnitZ()))
                     .toRotationMatrix();
    T.translation() = dist(rng) * dir - T.linear() * centre_target;
    if (!AllInside(rig.left, ProjectAll(rig.left, T, corners), 6.0)) continue;
    if (!AllInside(rig.right, ProjectAll(rig.right, rig.T_rightcam_leftcam() * T, corners), 6.0)) continue;
    poses.push_back(T);
  }
  return poses;
}

// findChessboardCorners may start from either end of the board; put its corners in our order.
void MatchOrder(const std::vector<cv::Point2f>& expected, std::vector<cv::Point2f>* found) {
  if (cv::norm(found->front() - expected.front()) > cv::norm(found->front() - expected.back())) {
    std::reverse(found->begin(), found->end());
  }
}

TEST(CalibrationTargetsTest, ChessboardCornersAreFoundWhereTheLensProjectsThem) {
  const StereoRig rig = SubsampledRig();
  const ChessboardTarget board = Board();
  StereoTargetRenderer renderer(rig);
  const std::vector<Eigen::Isometry3d> poses = BoardPoses(rig, board, 4);
  ASSERT_EQ(poses.size(), 4u);
  const std::vector<Eigen::Vector3d> corners = ChessboardCornersTarget(board);
  double sum2 = 0.0;
  int n = 0;
  for (const Eigen::Isometry3d& T : poses) {
    TargetViewOptions options;
    const StereoTargetView view = renderer.Render(board, T, options);
    for (const auto& [image, camera, T_cam] :
         {std::tuple{&view.left, &rig.left, T}, std::tuple{&view.right, &rig.right, rig.T_rightcam_leftcam() * T}}) {
      std::vector<cv::Point2f> found;
      ASSERT_TRUE(cv::findChessboardCorners(*image, cv::Size(board.inner_cols, board.inner_rows), found));
      cv::cornerSubPix(*image, found, cv::Size(3, 3), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
      const std::vector<cv::Point2f> expected = ProjectAll(*camera, T_cam, corners);
      MatchOrder(expected, &found);
      for (std::size_t i = 0; i < found.size(); ++i) {
        const double e = cv::norm(found[i] - expected[i]);
        EXPECT_LT(e, 0.5);
        sum2 += e * e;
        ++n;
      }
    }
  }
  const double rms = std::sqrt(sum2 / n);
  std::printf("chessboard corner rms %.3f px over %d corners\n", rms, n);
  EXPECT_LT(rms, 0.15);
}

// The point of the fixture: cv::stereoCalibrate on rendered views recovers the rig the renderer
// used (thesis 4.2 calibrated at 256 x 243 from 34 views).
TEST(CalibrationTargetsTest, StereoCalibrateOnRenderedViewsRecoversTheRig) {
  const StereoRig rig = SubsampledRig();
  const ChessboardTarget board = Board();
  StereoTargetRenderer renderer(rig);
  const std::vector<Eigen::Isometry3d> poses = BoardPoses(rig, board, 18);
  ASSERT_EQ(poses.size(), 18u);
  std::vector<cv::Point3f> object;
  for (const Eigen::Vector3d& p : ChessboardCornersTarget(board)) object.emplace_back(p.x(), p.y(), p.z());
  std::vector<std::vector<cv::Point3f>> objects;
  std::vector<std::vector<cv::Point2f>> left_points, right_points;
  const cv::Size pattern(board.inner_cols, board.inner_rows);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    TargetViewOptions options;
    options.noise_seed = 100 + k;
    const StereoTargetView view = renderer.Render(board, poses[k], options);
    std::vector<cv::Point2f> l, r;
    if (!cv::findChessboardCorners(view.left, pattern, l) || !cv::findChessboardCorners(view.right, pattern, r))
      continue;
    const cv::TermCriteria criteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3);
    cv::cornerSubPix(view.left, l, cv::Size(3, 3), cv::Size(-1, -1), criteria);
    cv::cornerSubPix(view.right, r, cv::Size(3, 3), cv::Size(-1, -1), criteria);
    MatchOrder(ProjectAll(rig.left, poses[k], ChessboardCornersTarget(board)), &l);
    MatchOrder(ProjectAll(rig.right, rig.T_rightcam_leftcam() * poses[k], ChessboardCornersTarget(board)), &r);
    objects.push_back(object);
    left_points.push_back(l);
    right_points.push_back(r);
  }
  ASSERT_GE(objects.size(), 15u);
  const cv::Size size(rig.left.width(), rig.left.height());
  cv::Mat k1, d1, k2, d2, rvecs, tvecs;
  const int flags = cv::CALIB_FIX_K3;
  const double rms1 = cv::calibrateCamera(objects, left_points, size, k1, d1, rvecs, tvecs, flags);
  const double rms2 = cv::calibrateCamera(objects, right_points, size, k2, d2, rvecs, tvecs, flags);
  cv::Mat r, t, e, f;
  const double rms = cv::stereoCalibrate(objects, left_points, right_points, k1, d1, k2, d2, size, r, t, e, f,
                                         cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3);
  std::printf("calibration rms: left %.3f right %.3f stereo %.3f px\n", rms1, rms2, rms);
  EXPECT_LT(rms, 0.2);
  for (const auto& [k, d, camera] : {std::tuple{&k1, &d1, &rig.left}, std::tuple{&k2, &d2, &rig.right}}) {
    EXPECT_NEAR(k->at<double>(0, 0), camera->fx(), 0.005 * camera->fx());
    EXPECT_NEAR(k->at<double>(1, 1), camera->fy(), 0.005 * camera->fy());
    EXPECT_NEAR(k->at<double>(0, 2), camera->cx(), 1.0);
    EXPECT_NEAR(k->at<double>(1, 2), camera->cy(), 1.0);
    EXPECT_NEAR(d->at<double>(0), camera->distortion().k1, 0.01);
    EXPECT_NEAR(d->at<double>(1), camera->distortion().k2, 0.003);
    std::printf("fx %.3f/%.3f cx %.2f/%.2f cy %.2f/%.2f k1 %.4f/%.4f k2 %.4f/%.4f\n", k->at<double>(0, 0), camera->fx(),
                k->at<double>(0, 2), camera->cx(), k->at<double>(1, 2), camera->cy(), d->at<double>(0),
                camera->distortion().k1, d->at<double>(1), camera->distortion().k2);
  }
  Eigen::Matrix3d r_eigen;
  Eigen::Vector3d t_eigen;
  cv::cv2eigen(r, r_eigen);
  cv::cv2eigen(t, t_eigen);
  const double angle_deg = Eigen::AngleAxisd(r_eigen * rig.R_right_left.transpose()).angle() * 180.0 / 3.14159265358979;
  EXPECT_LT(angle_deg, 0.2);
  EXPECT_LT((t_eigen - rig.T_right_left_m).norm(), 0.003);
}

TEST(CalibrationTargetsTest, DotGridIsFoundWhereTheLensProjectsIt) {
  const StereoRig rig = SubsampledRig();
  const DotGridTarget grid;
  TargetRenderer renderer(rig.left);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(-0.12, -0.08, 0.35);
  const cv::Mat image = renderer.Render(grid, T, TargetViewOptions{});
  cv::SimpleBlobDetector::Params params;
  params.blobColor = 255;  // white dots on black
  params.minArea = 4;
  std::vector<cv::Point2f> centers;
  ASSERT_TRUE(cv::findCirclesGrid(image, cv::Size(grid.cols, grid.rows), centers, cv::CALIB_CB_SYMMETRIC_GRID,
                                  cv::SimpleBlobDetector::create(params)));
  const std::vector<cv::Point2f> expected = ProjectAll(rig.left, T, DotCentersTarget(grid));
  MatchOrder(expected, &centers);
  for (std::size_t i = 0; i < centers.size(); ++i) EXPECT_LT(cv::norm(centers[i] - expected[i]), 0.35) << i;
}

}  // namespace
}  // namespace rover
