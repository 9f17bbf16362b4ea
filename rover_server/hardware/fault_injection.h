#pragma once

#include <string>
#include <vector>

#include "common/status/status.h"
#include "proto/safety.pb.h"

namespace rover {

// Injected faults, for rehearsing the rover's responses (rover_cli sim fault ...). Only a
// simulated rover has this seam; real hardware leaves RoverHardware::faults null, and the server
// refuses fault requests with the reason. Safe from any thread.
class FaultInjectionInterface {
 public:
  virtual ~FaultInjectionInterface() = default;
  // Starts (active) or ends a fault; an unknown kind is an error with the reason.
  virtual Status SetFault(proto::FaultKind kind, bool active) = 0;
  virtual std::vector<proto::FaultKind> ActiveFaults() const = 0;
};

// "stuck-wheel", "camera-dropout", ... as rover_cli spells them; "unknown" for anything else.
inline std::string FaultName(proto::FaultKind kind) {
  switch (kind) {
    case proto::FAULT_STUCK_WHEEL: return "stuck-wheel";
    case proto::FAULT_CAMERA_DROPOUT: return "camera-dropout";
    case proto::FAULT_CAMERA_NOISE: return "camera-noise";
    case proto::FAULT_ARM_ENCODER: return "arm-encoder";
    case proto::FAULT_SOFT_SOIL: return "soft-soil";
    default: return "unknown";
  }
}

}  // namespace rover
