#pragma once

#include <chrono>
#include <thread>

namespace rover {

// The rover's clock. On the simulator it is simulated time, which a 5 s move advances without
// costing 5 real seconds; on hardware it is a monotonic clock.
class ClockInterface {
 public:
  virtual ~ClockInterface() = default;
  virtual double NowS() const = 0;
  // Lets `duration_s` of this clock's time pass (an abrader held against a rock). The simulator
  // advances its time instead of waiting, or paces it by its real-time factor.
  virtual void SleepS(double duration_s) {
    if (duration_s > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
  }
};

}  // namespace rover
