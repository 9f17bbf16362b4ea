// The operator's stereo fix of a sample for the arm evaluation (rover_lab eval arm): the
// click-correlate-triangulate locator.
#include "rover_server/lab/operator_stereo_locator.h"

#include <cmath>
#include <string>
#include <vector>

#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/perception/pixel_locator.h"
#include "rover_server/sim/stereo_renderer.h"

namespace rover {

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
