#pragma once

#include "proto/options.pb.h"
#include "rover_server/behaviors/behavior.h"

namespace rover {

// Drives a signed distance as a series of bang-bang increments (thesis: 20 cm per 5 s), updating
// the estimate after each, so a stop or a collision leaves the estimate where the rover stopped.
class DriveDistanceBehavior : public Behavior {
 public:
  DriveDistanceBehavior(double distance_m, const proto::DriveOptions& options)
      : distance_m_(distance_m), increment_m_(options.increment_m()) {}
  std::string Name() const override { return "drive_forward"; }
  Outcome Run(BehaviorContext& context) override;

 private:
  double distance_m_;
  double increment_m_;
};

// Turns in place by a signed angle in bang-bang increments (thesis: 10 degrees per 5 s).
class RotateBehavior : public Behavior {
 public:
  RotateBehavior(double angle_deg, const proto::DriveOptions& options)
      : angle_deg_(angle_deg), increment_deg_(options.increment_deg()) {}
  std::string Name() const override { return "rotate"; }
  Outcome Run(BehaviorContext& context) override;

 private:
  double angle_deg_;
  double increment_deg_;
};

}  // namespace rover
