#include "rover_server/behaviors/rover_state.h"

#include <cmath>

namespace rover {

RoverStateSnapshot RoverStateStore::Snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return state_;
}

void RoverStateStore::ApplyOdometry(const DriveResult& motion) {
  if (!std::isfinite(motion.distance_m) || !std::isfinite(motion.rotation_rad)) return;
  std::lock_guard<std::mutex> lock(mutex_);
  // A bang-bang increment is either a straight line or a turn in place, so composing the two in
  // this order is exact for both.
  state_.T_world_rover = state_.T_world_rover.Compose({motion.distance_m, 0.0, motion.rotation_rad});
  state_.odometer_m += std::abs(motion.distance_m);
}

}  // namespace rover
