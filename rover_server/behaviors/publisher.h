#pragma once

#include "proto/envelope.pb.h"

namespace rover {

// Where behaviors send what the rover sees (stereo pairs, maps, sky images). The server
// implements it by broadcasting to every client on per-kind "latest" lanes, so publishing never
// waits on a client.
class PublisherInterface {
 public:
  virtual ~PublisherInterface() = default;
  virtual void PublishData(const proto::Envelope& envelope) = 0;
};

}  // namespace rover
