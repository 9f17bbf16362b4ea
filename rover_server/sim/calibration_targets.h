#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "common/camera/camera_model.h"
#include "common/camera/stereo_rig.h"
#include "common/geometry/pose2.h"

namespace rover {

class RayGrid;
class RenderScene;
class SimSkyCamera;
struct SceneOverlay;

// Planar targets for calibrating the navigation cameras (thesis 4.2). Target frame: origin at the
// first inner corner (chessboard) or first dot centre, x along a row, y down the columns, z into the
// target, so object points are (x, y, 0) in the order cv::findChessboardCorners / findCirclesGrid
// report them for an upright target. A view is rendered through the camera's own distortion,
// anti-aliased by supersampling, so cv::stereoCalibrate on N views recovers the rig.

struct ChessboardTarget {
  int inner_cols = 9;  // cv::Size(inner_cols, inner_rows) for findChessboardCorners
  int inner_rows = 6;  // unequal parities make the board's orientation unambiguous
  double square_m = 0.03;
  double margin_m = 0.03;  // white border beyond the outer squares
};

// White dots on a black plate (the thesis's fixtures).
struct DotGridTarget {
  int cols = 7;
  int rows = 5;
  double spacing_m = 0.04;
  double dot_diameter_m = 0.016;
  double margin_m = 0.03;
};

std::vector<Eigen::Vector3d> ChessboardCornersTarget(const ChessboardTarget& target);  // row-major
std::vector<Eigen::Vector3d> DotCentersTarget(const DotGridTarget& target);            // row-major

struct TargetViewOptions {
  int supersample = 4;  // rays per pixel side
  double noise_sigma_dn = 1.0;
  std::uint64_t noise_seed = 1;
  double background_dn = 70.0;  // the lab behind the target
  double black_dn = 25.0;
  double white_dn = 215.0;
};

// Renders views of a target held at T_cam_target in front of one camera. Builds the camera's
// supersampled rays once; each view then only intersects them with the target plane.
class TargetRenderer {
 public:
  TargetRenderer(const CameraModel& camera, int supersample = 4);
  ~TargetRenderer();
  cv::Mat Render(const ChessboardTarget& target, const Eigen::Isometry3d& T_cam_target,
                 const TargetViewOptions& options) const;
  cv::Mat Render(const DotGridTarget& target, const Eigen::Isometry3d& T_cam_target,
                 const TargetViewOptions& options) const;
  const CameraModel& camera() const { return camera_; }

 private:
  template <typename Paint>
  cv::Mat RenderPlane(const Eigen::Isometry3d& T_cam_target, const TargetViewOptions& options, Paint paint) const;

  CameraModel camera_;
  int supersample_;
  std::unique_ptr<RayGrid> rays_;
};

struct StereoTargetView {
  cv::Mat left;
  cv::Mat right;
};

// Both cameras of a rig looking at one target at T_leftcam_target (the right camera sees it at
// T_rightcam_leftcam * T_leftcam_target). Independent noise per camera.
class StereoTargetRenderer {
 public:
  explicit StereoTargetRenderer(const StereoRig& rig, int supersample = 4);
  StereoTargetView Render(const ChessboardTarget& target, const Eigen::Isometry3d& T_leftcam_target,
                          const TargetViewOptions& options) const;
  StereoTargetView Render(const DotGridTarget& target, const Eigen::Isometry3d& T_leftcam_target,
                          const TargetViewOptions& options) const;
  const StereoRig& rig() const { return rig_; }

 private:
  StereoRig rig_;
  TargetRenderer left_;
  TargetRenderer right_;
};

// Seeded poses T_leftcam_target of a target held in front of the pair the way one calibrates
// (thesis 4.2's 34 positions): directions spread over the left camera's field of view, where the
// distortion is observable, the target centre `min_distance_m`..`max_distance_m` away, turned
// towards the camera and tilted up to `max_tilt_rad`, kept only when both cameras see every target
// point at least `margin_px` inside the image. Returns fewer than `count` if the tries run out.
struct TargetPoseSpread {
  double min_distance_m = 0.3;
  double max_distance_m = 0.45;
  double max_azimuth_rad = 0.75;
  double max_elevation_rad = 0.55;
  double max_tilt_rad = 0.5;
  double margin_px = 6.0;
};
std::vector<Eigen::Isometry3d> SpreadTargetPoses(const StereoRig& rig, const std::vector<Eigen::Vector3d>& target_points,
                                                 int count, std::uint64_t seed, const TargetPoseSpread& spread = {});

// The sky camera's fixture (thesis 4.3): a black mat with a 9 x 9 grid of 2 cm white dots at 10 cm,
// lying on the floor of the yard (draped over its gentle relief) with its centre and row direction
// at T_world_mat. Dots are indexed row-major: column along the mat's x, row along its y.
struct FloorDotMat {
  Pose2 T_world_mat;
  int rows = 9;
  int cols = 9;
  double spacing_m = 0.10;
  double dot_diameter_m = 0.02;
  double border_m = 0.05;
};

// The overlay that draws the mat in a SimSkyCamera render.
SceneOverlay FloorDotMatOverlay(const FloorDotMat& mat);
// Dot centres in the world, on the rendered ground (RenderScene::RenderedGroundHeight).
std::vector<Eigen::Vector3d> FloorDotMatCentersWorld(const RenderScene& scene, const FloorDotMat& mat);
// The sky camera's image of the mat (no rover, no goals).
cv::Mat RenderSkyCalibrationView(const SimSkyCamera& sky, const FloorDotMat& mat, std::uint64_t noise_seed);

}  // namespace rover
