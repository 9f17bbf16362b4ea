#pragma once

#include <array>
#include <atomic>
#include <vector>

#include "common/status/status.h"
#include "proto/safety.pb.h"
#include "rover_server/hardware/fault_injection.h"

namespace rover {

// A locked left-front wheel stalling after 0.5 s, 40 grey levels of camera noise, joint 2's
// encoder off by 6 deg, soil losing 90% of the wheels' motion; nothing active at start.
proto::SimFaultOptions DefaultSimFaultOptions();
Status ValidateSimFaultOptions(const proto::SimFaultOptions& options);

// The simulated rover's injected faults: the switches and their sizes, read by the drive, the
// cameras and the arm on every motion or capture (so a fault set mid-motion takes effect at the
// next one). Safe from any thread.
class SimFaults : public FaultInjectionInterface {
 public:
  // `options` must have passed ValidateSimFaultOptions(); its active_at_start are set.
  explicit SimFaults(const proto::SimFaultOptions& options);

  Status SetFault(proto::FaultKind kind, bool active) override;
  std::vector<proto::FaultKind> ActiveFaults() const override;
  bool Active(proto::FaultKind kind) const;

  const proto::SimFaultOptions& options() const { return options_; }

 private:
  static constexpr int kKinds = 6;  // FaultKind values 0-5
  proto::SimFaultOptions options_;
  std::array<std::atomic<bool>, kKinds> active_{};
};

}  // namespace rover
