#pragma once

#include "common/status/status.h"
#include "proto/sim_physics.pb.h"

namespace rover {

// The simulated MicroArm-I's, cache's and instrument tray's physics (proto/sim_physics.proto).
// Defaults sized from the thesis (2.1.2, 2.2.2, 2.2.3) where it gives numbers and from the
// hardware's physics where it does not; deploy/config/sim_arm.textproto lists every one at its
// default value with the reason for it, and the two must agree.
proto::SimArmOptions DefaultSimArmOptions();
// The defaults with `overrides` merged over them field by field, except that a joint table in
// `overrides` replaces the default one (five joints, not ten): how RoverConfig's sim_arm, loaded
// from deploy/config and --config files, becomes the arm's options.
proto::SimArmOptions ResolveSimArmOptions(const proto::SimArmOptions& overrides);
// Checks every range once; the reason names the field.
Status ValidateSimArmOptions(const proto::SimArmOptions& options);

}  // namespace rover
