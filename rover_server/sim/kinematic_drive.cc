#include "rover_server/sim/kinematic_drive.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

namespace rover {
namespace {
constexpr double kStepS = 0.1;  // integration and stop-check step, simulated seconds
}

KinematicDrive::KinematicDrive(SimClock* clock, double speed_m_per_s, double turn_rate_rad_per_s,
                               Pose2 start)
    : clock_(clock), speed_m_per_s_(speed_m_per_s), turn_rate_rad_per_s_(turn_rate_rad_per_s),
      pose_(start) {}

DriveResult KinematicDrive::Forward(double duration_s) {
  return Move(duration_s, speed_m_per_s_, 0.0);
}

DriveResult KinematicDrive::Backward(double duration_s) {
  return Move(duration_s, -speed_m_per_s_, 0.0);
}

DriveResult KinematicDrive::TurnInPlace(double duration_s, TurnDirection direction) {
  return Move(duration_s, 0.0,
              direction == TurnDirection::kLeft ? turn_rate_rad_per_s_ : -turn_rate_rad_per_s_);
}

void KinematicDrive::Stop() { stop_generation_.fetch_add(1); }

std::optional<Pose2> KinematicDrive::TruePose() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pose_;
}

DriveResult KinematicDrive::Move(double duration_s, double forward_m_per_s,
                                 double yaw_rad_per_s) {
  DriveResult result;
  if (!(duration_s > 0.0) || !std::isfinite(duration_s)) return result;
  const unsigned generation = stop_generation_.load();
  const double pace = clock_->real_time_factor();
  double elapsed = 0.0;
  while (elapsed < duration_s) {
    if (stop_generation_.load() != generation) {
      result.stopped = true;
      break;
    }
    const double dt = std::min(kStepS, duration_s - elapsed);
    if (pace > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(dt / pace));
    {
      std::lock_guard<std::mutex> lock(mutex_);
      pose_ = pose_.Compose({forward_m_per_s * dt, 0.0, yaw_rad_per_s * dt});
    }
    clock_->Advance(dt);
    elapsed += dt;
  }
  result.duration_s = elapsed;
  result.distance_m = forward_m_per_s * elapsed;
  result.rotation_rad = yaw_rad_per_s * elapsed;
  return result;
}

}  // namespace rover
