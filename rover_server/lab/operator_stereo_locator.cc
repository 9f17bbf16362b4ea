// The operator's stereo fix of a sample for the arm evaluation (rover_lab eval arm): the rig
// calibrated from rendered chessboards and the click-correlate-triangulate locator.
#include "rover_server/lab/operator_stereo_locator.h"

#include <cmath>
#include <string>
#include <vector>

#include "rover_server/calibration/calibration_pattern.h"
#include "rover_server/calibration/stereo_calibration.h"
#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/perception/pixel_locator.h"
#include "rover_server/sim/calibration_targets.h"
#include "rover_server/sim/stereo_renderer.h"

namespace rover {

// Stereo calibration on rendered chessboards (thesis 4.2), by the rover's own procedure
// (rover_server/calibration: detection, per-camera then stereo calibration, worst views dropped):
// the calibration the evaluation's operator trusts is made the way the field's would be.
StatusOr<StereoCalibration> CalibrateStereoRig(const StereoRig& truth, std::uint64_t seed) {
  // 4 cm squares: 3 cm ones are too few pixels at 256 x 243 in the lens's periphery.
  const CalibrationPattern pattern = *ParseCalibrationPattern("chessboard:9x6:0.04");
  ChessboardTarget board;
  board.inner_cols = pattern.cols;
  board.inner_rows = pattern.rows;
  board.square_m = pattern.spacing_m;
  // The operator holds the board where both cameras see all of it (that much truth is allowed:
  // a person looks at the monitor); the corners themselves come from the images.
  constexpr int kViews = 24;
  const std::vector<Eigen::Isometry3d> poses = SpreadTargetPoses(truth, ChessboardCornersTarget(board), kViews, seed);
  const StereoTargetRenderer renderer(truth);
  std::vector<StereoViewDetection> views;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    TargetViewOptions view_options;
    view_options.noise_seed = seed * 1000 + k;
    const StereoTargetView view = renderer.Render(board, poses[k], view_options);
    StereoViewDetection d;
    d.files = {"view " + std::to_string(k) + " left", "view " + std::to_string(k) + " right"};
    d.left = DetectPattern(view.left, pattern, {}, &d.left_why);
    d.right = DetectPattern(view.right, pattern, {}, &d.right_why);
    if (d.left && d.right) AlignToReference(pattern, *d.left, &*d.right);
    views.push_back(std::move(d));
  }
  StatusOr<StereoCalibrationResult> calibrated =
      CalibrateStereo(views, pattern, cv::Size(truth.left.width(), truth.left.height()), DefaultStereoCalibrationOptions());
  if (!calibrated.ok()) return Status::Error("stereo calibration: " + calibrated.status().message());
  StereoCalibration out;
  out.rig = calibrated->rig;
  out.rig.T_rover_leftcam = truth.T_rover_leftcam;  // the design mount: not what a chessboard measures
  out.rms_px = calibrated->rms_px;
  out.views = calibrated->views_used;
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
