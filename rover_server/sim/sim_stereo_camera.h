#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>

#include "common/camera/stereo_rig.h"
#include "common/geometry/pose2.h"
#include "rover_server/hardware/stereo_camera.h"
#include "rover_server/sim/sim_faults.h"
#include "rover_server/sim/stereo_renderer.h"

namespace rover {

class SimClock;
class SimWorld;

// The navigation pair on the simulated rover: each Capture renders the yard from wherever the rover
// truly is (its Pose2 set on the terrain by PoseOnTerrain), at the subsampled or full resolution
// the options ask for, stamped with simulated time. The truth behind the last capture (3D points,
// ranges, rock ids, poses) stays available for evaluation; the autonomy only sees the images.
// The world is read, not owned: when the arm picks a sample up, SimRover rebuilds the renderer's
// scene (SimArm::SetOnRockRemoved), so the next capture no longer shows it.
class SimStereoCamera : public StereoCameraInterface {
 public:
  using PoseSource = std::function<Pose2()>;  // the rover's true pose, e.g. from the sim drive

  // `world` and `clock` must outlive the camera.
  SimStereoCamera(const SimWorld& world, std::shared_ptr<const StereoRenderer> renderer, PoseSource true_pose,
                  const SimClock& clock);

  // Thread-safe. Each capture draws fresh sensor noise (options noise_seed and the frame count).
  StatusOr<StereoFrame> Capture() override;

  // The truth of the last successful Capture, sharing its images; nullopt before the first.
  std::optional<StereoRender> LastRender() const;
  StereoResolution resolution() const { return resolution_; }
  // The rig of the captured images (the subsampled rig unless capture_full_resolution is set).
  const StereoRig& rig() const { return renderer_->rig(resolution_); }
  // The injected faults it obeys (camera-dropout, camera-noise); null: none. Must outlive it.
  void SetFaults(const SimFaults* faults) { faults_ = faults; }

 private:
  const SimWorld& world_;
  std::shared_ptr<const StereoRenderer> renderer_;
  PoseSource true_pose_;
  const SimClock& clock_;
  StereoResolution resolution_;
  mutable std::mutex mutex_;
  std::uint64_t frame_ = 0;
  std::optional<StereoRender> last_;
  const SimFaults* faults_ = nullptr;
};

}  // namespace rover
