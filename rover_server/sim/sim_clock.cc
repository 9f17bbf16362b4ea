#include "rover_server/sim/sim_clock.h"

namespace rover {

void SimClock::Advance(double dt_s) {
  if (!(dt_s > 0.0)) return;
  double expected = now_s_.load();
  while (!now_s_.compare_exchange_weak(expected, expected + dt_s)) {
  }
}

}  // namespace rover
