// The operator's stereo fix of a sample for the arm evaluation (rover_lab eval arm): the rig
// calibrated from rendered chessboards and the click-correlate-triangulate locator.
#include "rover_server/lab/operator_stereo_locator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/perception/pixel_locator.h"
#include "rover_server/sim/calibration_targets.h"
#include "rover_server/sim/stereo_renderer.h"

namespace rover {
namespace {

// ---------------------------------------------------------------------------------------------
// Stereo calibration on rendered chessboards (thesis 4.2).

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
    if (p.x < margin || p.y < margin || p.x > camera.width() - 1 - margin || p.y > camera.height() - 1 - margin) return false;
  }
  return true;
}

}  // namespace

StatusOr<StereoCalibration> CalibrateStereoRig(const StereoRig& truth, std::uint64_t seed) {
  ChessboardTarget board;
  board.square_m = 0.04;  // 3 cm squares are too few pixels at 256 x 243 in the lens's periphery
  StereoTargetRenderer renderer(truth);
  const std::vector<Eigen::Vector3d> corners = ChessboardCornersTarget(board);
  const Eigen::Vector3d centre_target(0.5 * (board.inner_cols - 1) * board.square_m,
                                      0.5 * (board.inner_rows - 1) * board.square_m, 0.0);
  std::mt19937 rng(static_cast<std::uint32_t>(seed * 7919 + 13));
  std::uniform_real_distribution<double> az(-0.75, 0.75), el(-0.55, 0.55), dist(0.3, 0.45), tilt(-0.5, 0.5);
  std::vector<cv::Point3f> object;
  for (const Eigen::Vector3d& p : corners) object.emplace_back(p.x(), p.y(), p.z());
  std::vector<std::vector<cv::Point3f>> objects;
  std::vector<std::vector<cv::Point2f>> left_points, right_points;
  const cv::Size pattern(board.inner_cols, board.inner_rows);
  constexpr int kViews = 24;
  for (int tries = 0; tries < 4000 && static_cast<int>(objects.size()) < kViews; ++tries) {
    const double a = az(rng), e = el(rng);
    const Eigen::Vector3d dir(std::sin(a) * std::cos(e), std::sin(e), std::cos(a) * std::cos(e));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-e, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(0.5 * tilt(rng), Eigen::Vector3d::UnitZ()))
                     .toRotationMatrix();
    T.translation() = dist(rng) * dir - T.linear() * centre_target;
    // The operator holds the board where both cameras see all of it (that much truth is allowed:
    // a person looks at the monitor); the corners themselves come from the images.
    const std::vector<cv::Point2f> expect_l = ProjectAll(truth.left, T, corners);
    const std::vector<cv::Point2f> expect_r = ProjectAll(truth.right, truth.T_rightcam_leftcam() * T, corners);
    if (!AllInside(truth.left, expect_l, 6.0) || !AllInside(truth.right, expect_r, 6.0)) continue;
    TargetViewOptions view_options;
    view_options.noise_seed = seed * 1000 + objects.size();
    const StereoTargetView view = renderer.Render(board, T, view_options);
    std::vector<cv::Point2f> l, r;
    if (!cv::findChessboardCorners(view.left, pattern, l) || !cv::findChessboardCorners(view.right, pattern, r)) continue;
    const cv::TermCriteria criteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3);
    cv::cornerSubPix(view.left, l, cv::Size(3, 3), cv::Size(-1, -1), criteria);
    cv::cornerSubPix(view.right, r, cv::Size(3, 3), cv::Size(-1, -1), criteria);
    // findChessboardCorners may start from either end of the board; the pattern's far end is not
    // ambiguous to a person, who would flip it.
    if (cv::norm(l.front() - expect_l.front()) > cv::norm(l.front() - expect_l.back())) std::reverse(l.begin(), l.end());
    if (cv::norm(r.front() - expect_r.front()) > cv::norm(r.front() - expect_r.back())) std::reverse(r.begin(), r.end());
    objects.push_back(object);
    left_points.push_back(l);
    right_points.push_back(r);
  }
  if (objects.size() < 10) return Status::Error("stereo calibration: only " + std::to_string(objects.size()) + " usable views");
  const cv::Size size(truth.left.width(), truth.left.height());
  cv::Mat k1, d1, k2, d2, rvecs, tvecs, r, t, e, f;
  const int flags = cv::CALIB_FIX_K3;
  cv::calibrateCamera(objects, left_points, size, k1, d1, rvecs, tvecs, flags);
  cv::calibrateCamera(objects, right_points, size, k2, d2, rvecs, tvecs, flags);
  StereoCalibration out;
  out.rms_px = cv::stereoCalibrate(objects, left_points, right_points, k1, d1, k2, d2, size, r, t, e, f,
                                   cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3);
  out.views = static_cast<int>(objects.size());
  auto camera = [&](const cv::Mat& k, const cv::Mat& d) {
    DistortionCoefficients dc;
    dc.k1 = d.at<double>(0);
    dc.k2 = d.at<double>(1);
    dc.p1 = d.at<double>(2);
    dc.p2 = d.at<double>(3);
    dc.k3 = d.total() > 4 ? d.at<double>(4) : 0.0;
    return CameraModel(size.width, size.height, k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2), dc);
  };
  out.rig.left = camera(k1, d1);
  out.rig.right = camera(k2, d2);
  cv::cv2eigen(r, out.rig.R_right_left);
  cv::cv2eigen(t, out.rig.T_right_left_m);
  out.rig.T_rover_leftcam = truth.T_rover_leftcam;  // the design mount: not what a chessboard measures
  return out;
}

OperatorStereoLocator::OperatorStereoLocator(const StereoRig& true_rig, const StereoRig& calibrated)
    : true_rig_(true_rig), calibrated_(calibrated) {}

StatusOr<Eigen::Vector3d> OperatorStereoLocator::Triangulate(const Eigen::Vector2d& l, const Eigen::Vector2d& r) const {
  const CalibratedGeometry geometry(calibrated_, 0.15, 4.0);
  Eigen::Vector3f p_left;
  float sigma = 0.f;
  if (!geometry.Triangulate(l.x(), l.y(), r.x(), r.y(), &p_left, &sigma)) return Status::Error("the rays do not meet");
  return Eigen::Vector3d(calibrated_.T_rover_leftcam * p_left.cast<double>());
}

StatusOr<OperatorStereoLocator::Fix> OperatorStereoLocator::Locate(const StereoRender& render,
                                                                   const Eigen::Vector3d& target_world) const {
  // The operator's click: the pixel nearest where the sample's centre appears.
  const Eigen::Vector3d p_cam = render.left.T_world_cam.inverse() * target_world;
  if (p_cam.z() <= 0.05) return Status::Error("the sample is behind the cameras");
  const Eigen::Vector2d click = true_rig_.left.Project(p_cam);
  if (!true_rig_.left.InImage(click)) return Status::Error("the sample is outside the left image");
  const int u = static_cast<int>(std::lround(click.x())), v = static_cast<int>(std::lround(click.y()));
  // What the console's click does on the rover (PerceptionService::LocateClick).
  const CalibratedGeometry geometry(calibrated_, 0.15, 4.0);
  StatusOr<PixelFix> located = LocateClickedPixel(render.left.image, render.right.image, geometry, u, v);
  if (!located.ok()) return located.status();
  Fix fix;
  fix.left_px = located->left_px;
  fix.right_px = located->right_px;
  fix.score = located->score;
  fix.p_rover_m = calibrated_.T_rover_leftcam * located->p_left_m.cast<double>();
  return fix;
}

}  // namespace rover
