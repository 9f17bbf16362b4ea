#pragma once

#include <cstdint>
#include <mutex>
#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/status/status.h"
#include "proto/sim_physics.pb.h"
#include "rover_server/hardware/arm.h"
#include "rover_server/sim/sim_clock.h"
#include "rover_server/sim/sim_rover_pose.h"
#include "rover_server/sim/world.h"

namespace rover {

// The 4-bar instrument tray under the body (thesis 2.1.1): a parallelogram linkage, so the
// instrument keeps facing down as it swings down and forward; its pad touches whatever surface
// (ground or rock) is highest under it.
class SimInstrumentTray : public InstrumentTrayInterface {
 public:
  SimInstrumentTray(const SimWorld* world, SimClock* clock, RoverPoseProvider T_world_rover,
                    const proto::SimArmOptions& options);

  // Swings towards `angle_rad` at the tray's speed, stopping at first contact when going down.
  // Returns whether the pad is touching a surface when the motion ends.
  StatusOr<bool> MoveTo(double angle_rad) override;
  double AngleRad() const override;

  // The pad's centre in the rover frame at a linkage angle.
  Eigen::Vector3d PadInRover(double angle_rad) const;
  // What the pad last touched: a rock id, 0 for the ground, nothing when not in contact.
  std::optional<std::uint32_t> ContactId() const;

 private:
  // Highest surface under the pad minus the pad's height (<= 0: touching), and what it is.
  double Clearance(double angle_rad, const Eigen::Isometry3d& T_world_rover,
                   std::uint32_t* what) const;

  const SimWorld* world_;
  SimClock* clock_;
  RoverPoseProvider T_world_rover_;
  proto::SimArmOptions options_;
  mutable std::mutex mutex_;
  double angle_rad_ = 0.0;
  std::optional<std::uint32_t> contact_;
};

}  // namespace rover
