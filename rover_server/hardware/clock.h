#pragma once

namespace rover {

// The rover's clock. On the simulator it is simulated time, which a 5 s move advances without
// costing 5 real seconds; on hardware it is a monotonic clock.
class ClockInterface {
 public:
  virtual ~ClockInterface() = default;
  virtual double NowS() const = 0;
};

}  // namespace rover
