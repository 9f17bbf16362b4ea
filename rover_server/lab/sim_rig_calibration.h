#pragma once

#include <cstdint>

#include "common/camera/stereo_rig.h"
#include "common/status/status.h"

namespace rover {

// The simulated navigation pair calibrated as the field would (thesis 4.2): rendered chessboard
// views, then rover_server/calibration's procedure (detection, per-camera then stereo
// calibration, worst views dropped). The mount (T_rover_leftcam) is not observable by it and
// stays the design value. Here in lab/, not in calibration/: it renders the targets with the
// simulator, which the calibration library must not depend on.
struct StereoCalibration {
  StereoRig rig;
  double rms_px = 0.0;
  int views = 0;
};
StatusOr<StereoCalibration> CalibrateStereoRig(const StereoRig& true_rig, std::uint64_t seed);

}  // namespace rover
