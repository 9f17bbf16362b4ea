#include "rover_server/sim/sim_faults.h"

#include <cmath>

namespace rover {

proto::SimFaultOptions DefaultSimFaultOptions() {
  proto::SimFaultOptions o;
  o.set_stuck_wheel(0);
  // A motor controller notices a stalled side within half a second.
  o.set_stuck_stall_s(0.5);
  // Twenty times the simulated sensors' own noise: terrain maps fall apart, as they would.
  o.set_camera_noise_sigma(40.0);
  o.set_arm_encoder_joint(2);
  // Three home windows' widths: enough to miss the sample, little enough to go unnoticed by eye.
  o.set_arm_encoder_offset_deg(6.0);
  o.set_soft_soil_slip(0.9);
  return o;
}

Status ValidateSimFaultOptions(const proto::SimFaultOptions& o) {
  for (int kind : o.active_at_start()) {
    if (kind < proto::FAULT_STUCK_WHEEL || kind > proto::FAULT_SOFT_SOIL) {
      return Status::Error("sim.faults.active_at_start: unknown fault kind " + std::to_string(kind));
    }
  }
  if (o.stuck_wheel() > 5) return Status::Error("sim.faults.stuck_wheel must be 0-5 (left front .. right rear)");
  if (!(o.stuck_stall_s() > 0.0 && o.stuck_stall_s() <= 5.0)) {
    return Status::Error("sim.faults.stuck_stall_s must be in (0, 5] s");
  }
  if (!(o.camera_noise_sigma() > 0.0 && o.camera_noise_sigma() <= 128.0)) {
    return Status::Error("sim.faults.camera_noise_sigma must be in (0, 128] grey levels");
  }
  if (o.arm_encoder_joint() < 1 || o.arm_encoder_joint() > 5) {
    return Status::Error("sim.faults.arm_encoder_joint must be 1-5");
  }
  if (!std::isfinite(o.arm_encoder_offset_deg()) || o.arm_encoder_offset_deg() == 0.0 ||
      std::abs(o.arm_encoder_offset_deg()) > 45.0) {
    return Status::Error("sim.faults.arm_encoder_offset_deg must be non-zero and within +/-45 deg");
  }
  if (!(o.soft_soil_slip() >= 0.5 && o.soft_soil_slip() < 1.0)) {
    return Status::Error("sim.faults.soft_soil_slip must be in [0.5, 1)");
  }
  return Status::Ok();
}

SimFaults::SimFaults(const proto::SimFaultOptions& options) : options_(options) {
  for (auto& a : active_) a = false;
  for (int kind : options_.active_at_start()) (void)SetFault(static_cast<proto::FaultKind>(kind), true);
}

Status SimFaults::SetFault(proto::FaultKind kind, bool active) {
  if (kind < proto::FAULT_STUCK_WHEEL || kind > proto::FAULT_SOFT_SOIL) {
    return Status::Error("unknown fault kind " + std::to_string(static_cast<int>(kind)) +
                         " (stuck-wheel, camera-dropout, camera-noise, arm-encoder or soft-soil)");
  }
  active_[kind] = active;
  return Status::Ok();
}

bool SimFaults::Active(proto::FaultKind kind) const {
  return kind > 0 && kind < kKinds && active_[kind].load();
}

std::vector<proto::FaultKind> SimFaults::ActiveFaults() const {
  std::vector<proto::FaultKind> out;
  for (int k = 1; k < kKinds; ++k) {
    if (active_[k]) out.push_back(static_cast<proto::FaultKind>(k));
  }
  return out;
}

}  // namespace rover
