#include "rover_server/sim/sim_clock.h"

#include <chrono>
#include <thread>

namespace rover {

void SimClock::Advance(double dt_s) {
  if (!(dt_s > 0.0)) return;
  double expected = now_s_.load();
  while (!now_s_.compare_exchange_weak(expected, expected + dt_s)) {
  }
}

void SimClock::SleepS(double duration_s) {
  if (!(duration_s > 0.0)) return;
  if (real_time_factor_ > 0.0) {
    std::this_thread::sleep_for(std::chrono::duration<double>(duration_s / real_time_factor_));
  }
  Advance(duration_s);
}

}  // namespace rover
