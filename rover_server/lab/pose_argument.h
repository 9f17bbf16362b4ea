#pragma once

#include <string>

#include "common/geometry/pose2.h"
#include "common/status/status.h"

namespace rover {

// A rover pose given on rover_lab's command line as "x_m,y_m,yaw_deg": three finite numbers
// (spaces after a number allowed), the yaw in degrees. Errors name the flag and the text, e.g.
// "--pose '1,2': expected three numbers x_m,y_m,yaw_deg".
StatusOr<Pose2> ParsePoseArgument(const std::string& flag, const std::string& text);

}  // namespace rover
