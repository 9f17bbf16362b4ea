#pragma once

#include <string>

#include "proto/commands.pb.h"

namespace rover {

// The archive's `kind` column: the Envelope body's field name ("telemetry", "ack", ...), or
// "unknown" for a body this build does not know.
std::string EnvelopeKindName(int body_case);
// The Envelope body case for a kind name, or -1.
int EnvelopeKindFromName(const std::string& name);
// "COMPLETED" for ACK_COMPLETED: the names the command history prints.
std::string AckStateShortName(proto::AckState state);
bool IsFinalAck(proto::AckState state);

}  // namespace rover
