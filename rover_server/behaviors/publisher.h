#pragma once

#include <string>

#include "proto/envelope.pb.h"
#include "proto/telemetry.pb.h"

namespace rover {

// Where behaviors send what the rover sees (stereo pairs, maps, sky images) and what it wants the
// operators told. The server implements it by broadcasting data to every client on per-kind
// "latest" lanes, so publishing never waits on a client, and events on the reliable lane.
class PublisherInterface {
 public:
  virtual ~PublisherInterface() = default;
  virtual void PublishData(const proto::Envelope& envelope) = 0;
  virtual void PublishEvent(proto::Severity severity, const std::string& source, const std::string& text) = 0;
};

}  // namespace rover
