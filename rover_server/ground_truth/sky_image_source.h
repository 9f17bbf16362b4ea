#pragma once

#include <functional>
#include <optional>
#include <string>

#include "common/status/status.h"
#include "proto/imagery.pb.h"
#include "rover_server/hardware/sky_camera.h"

namespace rover {

// Makes the console's sky view: capture the sky camera and attach its floor calibration's cubics.
using SkyImageSource = std::function<std::optional<proto::SkyImage>(double rover_time_s)>;

// Reads the calibration at `calibration_path` (relative to `deploy_dir` unless absolute). `sky`
// must outlive the source; a failed capture yields nothing rather than an error.
StatusOr<SkyImageSource> MakeSkyImageSource(SkyCameraInterface* sky, const std::string& calibration_path,
                                            const std::string& deploy_dir);

}  // namespace rover
