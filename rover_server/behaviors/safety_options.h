#pragma once

#include "common/status/status.h"
#include "proto/safety.pb.h"

namespace rover {

// The safety monitor's defaults (deploy/config/safety.textproto states the same): progress below
// half the command is a stall, 8 deg of turn on a straight step a held wheel, two recoveries
// (10 cm back, 30 deg aside), three refused registrations running, a look every increment,
// hazards over half a wheel (6.5 cm) within 55 cm of the centre, image noise over 10 grey levels.
proto::SafetyOptions DefaultSafetyOptions();
Status ValidateSafetyOptions(const proto::SafetyOptions& options);

}  // namespace rover
