#pragma once

#include <optional>

#include "common/geometry/pose2.h"

namespace rover {

// Where the rover really is, when something independent of the rover knows: the simulator, or the
// sky camera once calibrated. Used for evaluation and the operators' display only, never fed to
// the autonomy.
class GroundTruthInterface {
 public:
  virtual ~GroundTruthInterface() = default;
  virtual std::optional<Pose2> TruePose() const = 0;
};

}  // namespace rover
