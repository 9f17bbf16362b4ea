#pragma once

#include <atomic>

#include "rover_server/hardware/clock.h"

namespace rover {

// Simulated time. Devices advance it by the duration of what they simulate; with a real-time
// factor above zero they also wait that long (divided by the factor) on the wall clock, so a demo
// looks like the rover moving rather than teleporting.
class SimClock : public ClockInterface {
 public:
  explicit SimClock(double real_time_factor = 0.0) : real_time_factor_(real_time_factor) {}

  double NowS() const override { return now_s_.load(); }
  void Advance(double dt_s);
  void SleepS(double duration_s) override;
  double real_time_factor() const { return real_time_factor_; }

 private:
  std::atomic<double> now_s_{0.0};
  double real_time_factor_;
};

}  // namespace rover
