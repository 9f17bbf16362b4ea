#pragma once

#include <cstdint>
#include <memory>
#include <mutex>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "common/camera/stereo_rig.h"
#include "common/status/status.h"
#include "proto/sim_sensors.pb.h"

namespace rover {

class RayGrid;
class RenderScene;
class SimWorld;

// The simulated navigation pair's defaults (thesis 2.2.1), field by field in proto/sim_sensors.proto:
// 512x486 subsampled by 2, 120 deg lenses with strong barrel distortion (k1 -0.20, k2 0.021: the
// radial map r (1 + k1 r^2 + k2 r^4) rises everywhere since 9 k1^2 < 20 k2, so the lens never folds,
// corners included), 0.10 m baseline, pitched 20 deg down from 0.36 m at the front of the body.
proto::SimStereoOptions DefaultSimStereoOptions();
Status ValidateSimStereoOptions(const proto::SimStereoOptions& options);

// The lens a SimLensOptions describes at width x height pixels; fails if it folds inside the image.
StatusOr<CameraModel> MakeSimLens(const proto::SimLensOptions& lens, int width_px, int height_px);
// The rig the options describe, at full resolution (StereoRig::Scaled for the subsampled images).
StatusOr<StereoRig> MakeSimStereoRig(const proto::SimStereoOptions& options);

enum class StereoResolution { kFull, kSubsampled };

// One camera's rendered image and the truth behind each of its pixels.
struct SimCameraView {
  cv::Mat image;         // CV_8UC1
  cv::Mat points_cam_m;  // CV_32FC3: the surface point seen, in this camera's frame; NaN where sky
  cv::Mat range_m;       // CV_32FC1: its distance from the optical centre; NaN where sky
  cv::Mat id;            // CV_32SC1: rock id (> 0), 0 for soil, -1 for sky
  Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
  double gain = 0.0;  // automatic gain applied: grey levels per unit radiance
};

struct StereoRender {
  SimCameraView left;
  SimCameraView right;
  Eigen::Isometry3d T_world_rover = Eigen::Isometry3d::Identity();
  StereoResolution resolution = StereoResolution::kSubsampled;
};

// Renders the navigation pair by ray casting a RenderScene, directly in distorted image coordinates
// (each pixel's ray comes from CameraModel::Unproject, computed once), so images carry exactly the
// distortion of rig(). The subsampled images are rendered natively at the scaled model, not
// downsampled. Lighting: Lambert with the world's sun plus ambient, rock shadows on the ground and
// on each other; then automatic gain and Gaussian sensor noise.
//
// Render is const and may run concurrently; rebuilding the scene's rocks may not.
class StereoRenderer {
 public:
  static StatusOr<std::unique_ptr<StereoRenderer>> Create(std::shared_ptr<RenderScene> scene,
                                                          const proto::SimStereoOptions& options);
  // Builds its own scene from the world.
  static StatusOr<std::unique_ptr<StereoRenderer>> Create(const SimWorld& world,
                                                          const proto::SimStereoOptions& options);
  ~StereoRenderer();

  const StereoRig& rig(StereoResolution resolution) const {
    return resolution == StereoResolution::kFull ? rig_full_ : rig_subsampled_;
  }
  const proto::SimStereoOptions& options() const { return options_; }
  RenderScene& scene() { return *scene_; }
  const std::shared_ptr<RenderScene>& shared_scene() const { return scene_; }

  // Renders the pair seen from a rover at T_world_rover (see PoseOnTerrain). The same pose, resolution
  // and noise_seed give the same images bit for bit; the two cameras draw independent noise.
  // Reuses `out`'s buffers when their sizes match, so a caller that keeps an earlier render must
  // pass a fresh StereoRender.
  void Render(const Eigen::Isometry3d& T_world_rover, StereoResolution resolution, std::uint64_t noise_seed,
              StereoRender* out) const;
  StereoRender Render(const Eigen::Isometry3d& T_world_rover, StereoResolution resolution,
                      std::uint64_t noise_seed) const;

 private:
  StereoRenderer(std::shared_ptr<RenderScene> scene, const proto::SimStereoOptions& options, StereoRig full);
  const RayGrid& Grid(StereoResolution resolution, int camera) const;
  void RenderView(const RayGrid& grid, const Eigen::Isometry3d& T_world_cam, std::uint64_t seed,
                  SimCameraView* view) const;

  std::shared_ptr<RenderScene> scene_;
  proto::SimStereoOptions options_;
  StereoRig rig_full_;
  StereoRig rig_subsampled_;
  // Ray grids per camera (0 left, 1 right): the subsampled ones built up front, the
  // full-resolution ones on first use.
  std::unique_ptr<RayGrid> subsampled_grids_[2];
  mutable std::once_flag full_grids_once_;
  mutable std::unique_ptr<RayGrid> full_grids_[2];
};

}  // namespace rover
