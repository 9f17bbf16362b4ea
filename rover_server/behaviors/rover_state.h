#pragma once

#include <mutex>

#include "common/geometry/pose2.h"
#include "rover_server/hardware/drive.h"

namespace rover {

struct RoverStateSnapshot {
  Pose2 T_world_rover;     // the rover's best estimate of its pose
  double odometer_m = 0.0; // |distance| driven, as the drive reports it
};

// The rover's belief about itself, shared between the behavior that moves the rover and the
// server that publishes it. Dead reckoning for now; the EKF replaces the update, not this seam.
class RoverStateStore {
 public:
  explicit RoverStateStore(Pose2 start = {}) : state_{start, 0.0} {}

  RoverStateSnapshot Snapshot() const;
  // Integrates what the drive believes it did into the estimate.
  void ApplyOdometry(const DriveResult& motion);

 private:
  mutable std::mutex mutex_;
  RoverStateSnapshot state_;
};

}  // namespace rover
