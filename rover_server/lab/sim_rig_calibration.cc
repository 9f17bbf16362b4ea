// The simulated stereo pair calibrated from rendered chessboards, for the arm evaluation
// (rover_lab eval arm): the calibration its operator trusts, made the way the field's would be.
#include "rover_server/lab/sim_rig_calibration.h"

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "rover_server/calibration/calibration_pattern.h"
#include "rover_server/calibration/stereo_calibration.h"
#include "rover_server/sim/calibration_targets.h"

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

}  // namespace rover
