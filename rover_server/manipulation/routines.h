#pragma once

#include <cstdint>
#include <optional>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "common/status/status.h"
#include "proto/manipulation.pb.h"
#include "rover_server/manipulation/arm_controller.h"

namespace rover {

// What a routine works on: a sample's 3D location as the stereo cameras saw it (a point on its
// visible surface, rover frame), with its diameter when segmentation measured it.
struct RoutineTarget {
  Eigen::Vector3d p_rover_m = Eigen::Vector3d::Zero();
  double size_m = 0.0;          // 0: unknown, the options' nominal size is assumed
  std::uint32_t sample_id = 0;  // 0 for a bare point
};

struct TrenchRequest {
  double x_m = 0.0, y_m = 0.0;  // start, rover frame (on the surface)
  double length_m = 0.0;        // towards the arm's base, along its plane
  double depth_m = 0.0;
  bool adaptive = true;         // false: the fixed pattern (the baseline)
};

struct RoutineOutcome {
  ArmStatus status;
  proto::ArmRoutineResult result;
  cv::Mat micro_image;  // image: the close-up, BGR
};

// Locates a sample again through the stereo cameras after the rover moved (the instrument
// deployment drives up to its sample). `predicted_rover_m` is where dead reckoning puts it now.
class TargetTracker {
 public:
  virtual ~TargetTracker() = default;
  virtual StatusOr<Eigen::Vector3d> Relocate(const Eigen::Vector3d& predicted_rover_m) = 0;
};

// Checks a routine's target before anything moves: finite, not under the rover's body, reachable
// inside the joint limits at the routine's working poses, room in the cache. kRefused or
// kUnreachable with the reason, or OK.
ArmStatus CheckAcquire(const ArmController& arm, const RoutineTarget& target);
ArmStatus CheckImage(const ArmController& arm, const RoutineTarget& target);
ArmStatus CheckAbrade(const ArmController& arm, const RoutineTarget& target);
ArmStatus CheckDeploy(const ArmController& arm, const RoutineTarget& target);
ArmStatus CheckTrench(const ArmController& arm, const TrenchRequest& request);

// The thesis's user-initiated routines (3.5.4, 3.6, 4.7). Each homes the arm first if it is not,
// starts and ends stowed, reports progress, stops when cancelled (leaving the arm where it
// stopped), and on a fault or strain over the limit lifts the tool clear and stows before failing
// with the reason.
//
// Acquire and cache: jaw open over the sample, down until the mouth line runs through it, close,
// check the jaw stopped on something (and how big it is), retry a little to either side, lift,
// carry to the cache, deposit, and record it in the cache model.
RoutineOutcome AcquireAndCache(ArmController& arm, const RoutineTarget& target, const RoutineControl& control);
// Micro-camera close-up from straight above; the image comes back in the outcome.
RoutineOutcome ImageSample(ArmController& arm, const RoutineTarget& target, const RoutineControl& control);
// The rotary abrader down onto the rock until the gauges' force estimate is inside the band, held
// there (adjusting) for the abrasion time; a contact far below the rock's located point is soil
// beside it and is retried.
RoutineOutcome AbradeSample(ArmController& arm, const RoutineTarget& target, const RoutineControl& control);
// Drives until the sample lies under the 4-bar tray's pad (turning to it, visual fixes while it
// is in view when a tracker is given, slip measured between fixes), lowers the pad, and checks
// from the height where it stopped that it rests on the sample, nudging the rover if not.
RoutineOutcome DeployInstrument(ArmController& arm, const RoutineTarget& target, TargetTracker* tracker,
                                const RoutineControl& control);
// Force-adaptive trenching (thesis 3.6): passes along the trench, each bite sized from the strain
// the last pass raised so the links' peak strain sits near a target under their limit, lifting
// mid-stroke when the soil gets harder. With request.adaptive false, the fixed pattern.
RoutineOutcome DigTrench(ArmController& arm, const TrenchRequest& request, const RoutineControl& control);

}  // namespace rover
