#include "rover_server/sim/sim_options.h"

#include <cmath>

namespace rover {

Status ValidateSimOptions(const proto::SimOptions& options) {
  if (!(options.forward_speed_m_per_s() > 0.0) || !std::isfinite(options.forward_speed_m_per_s())) {
    return Status::Error("sim.forward_speed_m_per_s must be > 0 (thesis: 0.04)");
  }
  if (!(options.turn_rate_deg_per_s() > 0.0) || !std::isfinite(options.turn_rate_deg_per_s())) {
    return Status::Error("sim.turn_rate_deg_per_s must be > 0 (thesis: 2)");
  }
  if (!(options.real_time_factor() >= 0.0) || !std::isfinite(options.real_time_factor())) {
    return Status::Error("sim.real_time_factor must be >= 0 (0 = as fast as possible)");
  }
  if (!std::isfinite(options.start_x_m()) || !std::isfinite(options.start_y_m()) ||
      !std::isfinite(options.start_yaw_deg())) {
    return Status::Error("sim.start_* must be finite");
  }
  return Status::Ok();
}

}  // namespace rover
