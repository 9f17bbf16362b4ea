#pragma once

#include <memory>

#include "proto/commands.pb.h"
#include "proto/options.pb.h"
#include "rover_server/behaviors/behavior.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/manipulation/arm_controller.h"
#include "rover_server/manipulation/routines.h"
#include "rover_server/manipulation/sample_catalog.h"

namespace rover {

struct BehaviorOrRejection;

// What the arm's behaviors share: the controller (homing, hand-eye, cache), the samples the rover
// knows by id, the pose estimate that places them, and a stereo tracker when the rover has
// cameras for it (the deployment's visual fixes; without one it drives open loop).
struct ArmServices {
  std::unique_ptr<ArmController> controller;
  SampleCatalog catalog;
  RoverStateStore* state = nullptr;
  TargetTracker* tracker = nullptr;
};

// The arm for this hardware (null when it has no arm, strain gauges, home sensors or clock), with
// `options` resolved over the defaults; the reason when the options are invalid.
StatusOr<std::unique_ptr<ArmServices>> MakeArmServices(RoverHardware* hardware, RoverStateStore* state,
                                                       const proto::ManipulationOptions& options);

// True for the commands that move the arm or the tray (home, acquire, image, abrade, deploy,
// trench): the ones refused while the rover drives.
bool IsArmCommand(const proto::Command& command);

// Validates an arm command's target before it is queued (the target exists, is finite, is not
// under the body, is reachable, the cache has room) and builds its behavior.
BehaviorOrRejection MakeArmBehavior(const proto::Command& command, ArmServices* arm);

// Homes MicroArm-I on its IR sensors (thesis 2.2.3) and stows it; the server queues one at
// start-up when the options ask.
std::unique_ptr<Behavior> MakeHomeArmBehavior(ArmServices* arm);

}  // namespace rover
