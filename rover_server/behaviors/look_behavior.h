#pragma once

#include "rover_server/behaviors/behavior.h"

namespace rover {

// The `look` command: one pass of the perception service (stereo pair, terrain map, world map,
// published to every client).
class LookBehavior : public Behavior {
 public:
  std::string Name() const override { return "look"; }
  Outcome Run(BehaviorContext& context) override;
};

// Runs a look if perception is wired and the options ask for one after motions; a failed look
// is reported in the outcome's message but never fails the motion itself.
std::string LookAfterMotion(BehaviorContext& context);

}  // namespace rover
