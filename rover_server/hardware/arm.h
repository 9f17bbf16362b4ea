#pragma once

#include <array>
#include <string>

#include <opencv2/core/mat.hpp>

#include "common/status/status.h"

namespace rover {

inline constexpr int kArmJoints = 5;
using JointAngles = std::array<double, kArmJoints>;  // radians, joints 1..5 of appendix A

struct ArmMotionResult {
  JointAngles reached{};  // encoder angles when the motion ended
  bool stopped = false;   // Stop() ended it early
  std::string fault;      // non-empty when the arm could not move (limit, stall)
};

// MicroArm-I (thesis 2.1.2): five revolute joints behind 200:1 harmonic drives, non-backdrivable,
// with a multifunction end effector (gripper-scoop, rotary abrader, micro-camera).
class ArmInterface {
 public:
  virtual ~ArmInterface() = default;
  // Moves every joint to its target at the motors' speed limits; blocks until done or stopped.
  virtual ArmMotionResult MoveTo(const JointAngles& target_rad) = 0;
  virtual JointAngles ReadJoints() const = 0;
  virtual void Stop() = 0;  // safe from any thread
  virtual Status SetGripperOpen(bool open) = 0;
  virtual Status SetAbraderOn(bool on) = 0;
  virtual StatusOr<cv::Mat> CaptureMicroImage() = 0;  // the end effector's close-up camera
};

// Strain gauges on the two instrumented links (thesis 2.2.2), in microstrain, bending about the
// joint axes. Contact forces at the tip show up here; the Jacobian turns them into a rough force.
class StrainGaugeInterface {
 public:
  virtual ~StrainGaugeInterface() = default;
  virtual std::array<double, 2> ReadMicrostrain() const = 0;
};

// IR emitter/detector home sensors, one per joint (thesis 2.2.3): true while the joint sits in
// its home window, which lets the arm locate itself absolutely to about 1 degree.
class HomeSensorInterface {
 public:
  virtual ~HomeSensorInterface() = default;
  virtual std::array<bool, kArmJoints> ReadHomeSensors() const = 0;
};

// The science instrument tray under the body, deployed down and forward by a 4-bar linkage to
// bring a fixed instrument against a sample (thesis 2.1.1).
class InstrumentTrayInterface {
 public:
  virtual ~InstrumentTrayInterface() = default;
  // Swings the linkage to `angle_rad` (0 = stowed); blocks; reports whether the instrument touched.
  virtual StatusOr<bool> MoveTo(double angle_rad) = 0;
  virtual double AngleRad() const = 0;
};

}  // namespace rover
