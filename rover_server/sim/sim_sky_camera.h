#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>

#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "common/camera/camera_model.h"
#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/sim_sensors.pb.h"
#include "rover_server/hardware/sky_camera.h"

namespace rover {

class RayGrid;
class RenderScene;
class SimWorld;
struct SceneOverlay;

// Defaults (thesis 4.3): 640x480 grayscale, 120 deg lens with the navigation cameras' barrel
// distortion, 3.5 m above the yard centre looking straight down, north up; 2x2 supersampling.
proto::SimSkyCameraOptions DefaultSimSkyCameraOptions();
Status ValidateSimSkyCameraOptions(const proto::SimSkyCameraOptions& options);

// The overhead camera over the simulated yard: terrain, rocks and their shadows, the goal markers
// of World.goals (white rings with a centre dot, kGoalMarker*), and the rover as its body and
// wheels with the white cross on top (thesis 4.3), all through the distorted lens. Its exact
// world <-> pixel mapping is exposed so tests and evaluation can grade against it. Like
// SimStereoCamera it reads the world between changes to it and shares the scene's rebuilds.
class SimSkyCamera : public SkyCameraInterface {
 public:
  // Returns the rover's true pose, or nullopt when there is no rover to draw.
  using PoseSource = std::function<std::optional<Pose2>()>;

  // `world` must outlive the camera (the rover's 3D pose is set on its terrain at each capture).
  static StatusOr<std::unique_ptr<SimSkyCamera>> Create(const SimWorld& world, std::shared_ptr<RenderScene> scene,
                                                        const proto::SimSkyCameraOptions& options,
                                                        PoseSource rover_pose);
  ~SimSkyCamera() override;

  // CV_8UC1 at width_px x height_px: the yard with the rover at its true pose and the goals.
  StatusOr<cv::Mat> Capture() override;

  // Renders the yard with whatever `overlay` adds (rover, goals, calibration mat).
  cv::Mat Render(const SceneOverlay& overlay, std::uint64_t noise_seed) const;
  // The overlay Capture uses: the rover at T_world_rover (if given) and the world's goals.
  SceneOverlay DefaultOverlay(const std::optional<Eigen::Isometry3d>& T_world_rover) const;

  const CameraModel& camera() const { return camera_; }
  const Eigen::Isometry3d& T_world_cam() const { return T_world_cam_; }
  // Pixel of a world point, or nullopt when it is behind the camera or outside the image.
  std::optional<Eigen::Vector2d> WorldToPixel(const Eigen::Vector3d& p_world) const;
  // Where a pixel's ray meets the rendered ground (rocks and rover ignored), or nullopt.
  std::optional<Eigen::Vector3d> PixelToGround(const Eigen::Vector2d& pixel) const;
  // The centre of the rover's cross, in the world, for a rover at T_world_rover.
  static Eigen::Vector3d CrossCenterWorld(const Eigen::Isometry3d& T_world_rover);

 private:
  SimSkyCamera(const SimWorld& world, std::shared_ptr<RenderScene> scene, const proto::SimSkyCameraOptions& options,
               CameraModel camera, PoseSource rover_pose);

  const SimWorld& world_;
  std::shared_ptr<RenderScene> scene_;
  proto::SimSkyCameraOptions options_;
  CameraModel camera_;
  Eigen::Isometry3d T_world_cam_ = Eigen::Isometry3d::Identity();
  std::unique_ptr<RayGrid> rays_;
  PoseSource rover_pose_;
  std::mutex mutex_;
  std::uint64_t frame_ = 0;
};

}  // namespace rover
