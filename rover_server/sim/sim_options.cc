#include "rover_server/sim/sim_options.h"

#include <cmath>

namespace rover {

Status ValidateSimOptions(const proto::SimOptions& options) {
  if (options.world_file().empty()) return Status::Error("sim.world_file must name a World text file");
  if (!(options.real_time_factor() >= 0.0) || !std::isfinite(options.real_time_factor())) {
    return Status::Error("sim.real_time_factor must be >= 0 (0 = as fast as possible)");
  }
  return Status::Ok();
}

}  // namespace rover
