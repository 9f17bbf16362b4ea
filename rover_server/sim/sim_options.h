#pragma once

#include "common/status/status.h"
#include "proto/options.pb.h"

namespace rover {

// Checks ranges once at start-up, so the simulator never runs on a nonsensical setting.
Status ValidateSimOptions(const proto::SimOptions& options);

}  // namespace rover
