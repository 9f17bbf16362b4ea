#pragma once

#include <cstddef>
#include <mutex>
#include <string>

#include "common/status/status.h"
#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/persistent_state.h"

namespace rover {

// What the rover keeps across a restart of its server: the samples it knows (designated or
// found), what its sample cache holds, the arm's homing, and the world map. The server saves after
// every command that ends and restores once at start; the store behind PersistentStateInterface
// is the mission archive's state table. `arm` and `perception` may be null (no arm, no cameras).
class StateKeeper {
 public:
  // The arm's encoders may differ by this much from what they read when the state was saved and
  // still be trusted: a power cycle moves them by up to the encoders' power-up error (degrees),
  // an arm left where it was moves them by none.
  static constexpr double kEncoderToleranceRad = 0.005;

  StateKeeper(PersistentStateInterface* store, ArmServices* arm, PerceptionService* perception)
      : store_(store), arm_(arm), perception_(perception) {}

  // Puts back what the last save kept. Returns a sentence for the operators' event saying what
  // came back (empty when nothing had been saved); `*arm_homed` tells whether homing came back,
  // so the server need not home again at start-up. A saved state that does not parse is reported
  // in the sentence and ignored.
  std::string Restore(bool* arm_homed);
  // Saves the state as it is now (the world map only when a look has changed it since).
  Status Save();

 private:
  std::string RestoreRover(const std::string& bytes, bool* arm_homed);
  std::string RestoreWorld(const std::string& bytes);

  PersistentStateInterface* store_;
  ArmServices* arm_;
  PerceptionService* perception_;
  std::mutex save_mutex_;
  std::size_t saved_world_maps_ = 0;
};

}  // namespace rover
