#pragma once

#include "common/status/status.h"
#include "proto/options.pb.h"

namespace rover {

Status ValidateServerOptions(const proto::ServerOptions& options);

}  // namespace rover
