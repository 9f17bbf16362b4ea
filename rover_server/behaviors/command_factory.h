#pragma once

#include <memory>
#include <string>

#include "proto/commands.pb.h"
#include "proto/options.pb.h"
#include "rover_server/behaviors/behavior.h"

namespace rover {

// A command turned into the behavior that carries it out, or the reason it cannot be.
struct BehaviorOrRejection {
  std::unique_ptr<Behavior> behavior;
  proto::Reason reason = proto::REASON_NONE;
  std::string message;
};

// The name acks and logs use for a command's kind, e.g. "drive_forward"; "unknown" when unset.
std::string CommandName(const proto::Command& command);

struct ArmServices;
struct NavigationSetup;

// Validates a motion command's arguments at the boundary and builds its behavior. Session-level
// commands (stop, authority) are not behaviors; they are the server's to handle. Arm commands
// need `arm` (rejected without one); goto and roam need `navigation` (likewise).
BehaviorOrRejection MakeBehavior(const proto::Command& command, const proto::DriveOptions& drive,
                                 ArmServices* arm = nullptr, const NavigationSetup* navigation = nullptr);

}  // namespace rover
