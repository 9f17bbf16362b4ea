#pragma once

#include "common/status/status.h"
#include "proto/estimation.pb.h"

namespace rover {

// The thesis's estimator (3.3): each map registered against the previous one, eq. 3.16's
// measurement with the gains G = 1.9 / 1.9 / 1.2 of its roaming trial, process noise sized to the
// simulated drive's slip (docs/estimation.md says how it was measured).
proto::EstimationOptions DefaultEstimationOptions();
proto::EkfOptions DefaultEkfOptions();
// Checks every range once; the message names the field.
Status ValidateEstimationOptions(const proto::EstimationOptions& options);

}  // namespace rover
