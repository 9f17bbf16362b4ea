#pragma once

#include "common/status/status.h"
#include "proto/options.pb.h"

namespace rover {

Status ValidateDriveOptions(const proto::DriveOptions& options);

}  // namespace rover
