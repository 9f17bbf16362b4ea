#pragma once

#include <atomic>
#include <mutex>

#include "common/geometry/pose2.h"
#include "rover_server/hardware/drive.h"
#include "rover_server/hardware/ground_truth.h"
#include "rover_server/sim/sim_clock.h"

namespace rover {

// A drive that does exactly what it is told: no slip, no obstacles. The stand-in until the Mars
// yard's drive exists, and a reference the slip model is compared against.
class KinematicDrive : public DriveInterface, public GroundTruthInterface {
 public:
  KinematicDrive(SimClock* clock, double speed_m_per_s, double turn_rate_rad_per_s, Pose2 start);

  DriveResult Forward(double duration_s) override;
  DriveResult Backward(double duration_s) override;
  DriveResult TurnInPlace(double duration_s, TurnDirection direction) override;
  void Stop() override;
  double NominalSpeedMPerS() const override { return speed_m_per_s_; }
  double NominalTurnRateRadPerS() const override { return turn_rate_rad_per_s_; }

  std::optional<Pose2> TruePose() const override;

 private:
  // Integrates a body-frame velocity for up to duration_s in small steps, pacing on the wall clock
  // when the sim clock asks for it, and ends early on Stop().
  DriveResult Move(double duration_s, double forward_m_per_s, double yaw_rad_per_s);

  SimClock* clock_;
  double speed_m_per_s_;
  double turn_rate_rad_per_s_;
  mutable std::mutex mutex_;
  Pose2 pose_;
  std::atomic<unsigned> stop_generation_{0};
};

}  // namespace rover
