#pragma once

#include <cstdint>

#include "proto/envelope.pb.h"

namespace rover {

// Where the server hands every envelope it sends or receives for the mission archive. The server
// knows only this seam; rover_server/archive implements it over SQLite, and null means no archive.
class EnvelopeRecorder {
 public:
  enum class Direction { kReceived = 0, kSent = 1 };

  virtual ~EnvelopeRecorder() = default;
  // Queues the envelope for a background writer and returns at once: telemetry, images, maps,
  // heartbeats. May drop it (and count it) when the writer has fallen far behind.
  virtual void Record(Direction direction, std::uint32_t client_id, const proto::Envelope& envelope) = 0;
  // Returns only once the envelope, and everything recorded before it, is committed, or once
  // recording has stopped (a full disk): acks and events leave the server after this returns, so
  // none that a client saw can be missing from the archive after a crash. `client_id` 0: every client.
  virtual void RecordDurable(Direction direction, std::uint32_t client_id, const proto::Envelope& envelope) = 0;
};

}  // namespace rover
