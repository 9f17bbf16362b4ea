#pragma once

#include <string>

namespace rover {

enum class TurnDirection { kLeft, kRight };  // left = counter-clockwise seen from above

// What the drive believes it did: commanded rates times the time the motors actually ran, which is
// wheel odometry, not the truth. The estimator, not this interface, decides where the rover is.
struct DriveResult {
  double duration_s = 0.0;    // time the motors ran
  double distance_m = 0.0;    // signed odometric distance along the body's x axis
  double rotation_rad = 0.0;  // signed odometric rotation, counter-clockwise positive
  bool stopped = false;       // Stop() ended the motion early
  bool collided = false;      // a bumper or stall ended the motion early
  std::string fault;          // non-empty when the drive could not run
};

// LSR's skid-steered drive, moved in bang-bang increments (thesis 2.1.1: forward, reverse and
// rotation; the three motors on each side are ganged).
class DriveInterface {
 public:
  virtual ~DriveInterface() = default;

  // Each call blocks until the motion ends, is stopped, or meets an obstacle.
  virtual DriveResult Forward(double duration_s) = 0;
  virtual DriveResult Backward(double duration_s) = 0;
  virtual DriveResult TurnInPlace(double duration_s, TurnDirection direction) = 0;

  // Ends any motion in progress as soon as possible. Safe from any thread; a motion that starts
  // after Stop() returns runs normally.
  virtual void Stop() = 0;

  // Nominal rates of the bang-bang motions, used to turn distances into durations.
  virtual double NominalSpeedMPerS() const = 0;
  virtual double NominalTurnRateRadPerS() const = 0;
};

}  // namespace rover
