#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>

#include "common/status/status.h"
#include "proto/envelope.pb.h"

namespace rover {

// A frame is a 4-byte big-endian payload length followed by the payload: one serialized Envelope.
inline constexpr std::size_t kFrameHeaderBytes = 4;
// The default hard limit for one frame's payload; ServerOptions may lower it, never raise it past
// kAbsoluteMaxFrameBytes.
inline constexpr std::uint32_t kDefaultMaxFrameBytes = 16u << 20;
inline constexpr std::uint32_t kAbsoluteMaxFrameBytes = 64u << 20;

// Microseconds since the Unix epoch on this machine's wall clock, for Envelope.stamp_us.
std::uint64_t WallClockMicros();

// An empty envelope stamped with the wall clock now. Every envelope sent starts here, so archives
// and replays can order them.
proto::Envelope NewEnvelope();

// Serializes the envelope into one frame (header + payload), or says why not: a payload over
// max_frame_bytes (the peer would refuse it) or over kAbsoluteMaxFrameBytes.
StatusOr<std::string> EncodeFrameChecked(const proto::Envelope& envelope,
                                         std::uint32_t max_frame_bytes = kAbsoluteMaxFrameBytes);

// EncodeFrameChecked at the absolute limit, for envelopes that cannot be that large (hello,
// heartbeat, commands). Over the limit it returns an empty string, never a frame whose header
// disagrees with its payload.
std::string EncodeFrame(const proto::Envelope& envelope);

// Reads the payload length from a 4-byte header.
std::uint32_t DecodeFrameLength(const unsigned char header[kFrameHeaderBytes]);

// Parses one payload into an envelope, or says why it cannot.
Status DecodeEnvelope(const std::string& payload, proto::Envelope* envelope);

// Splits a byte stream into frames. Used where bytes arrive in arbitrary pieces (tests, replay).
class FrameDecoder {
 public:
  explicit FrameDecoder(std::uint32_t max_frame_bytes = kDefaultMaxFrameBytes)
      : max_frame_bytes_(max_frame_bytes) {}

  // Appends bytes. Returns an error, and accepts nothing more, once a header announces a frame over
  // the limit: the stream cannot be trusted after that.
  Status Feed(const char* data, std::size_t size);

  // Pops the next complete payload, if any.
  bool Next(std::string* payload);

 private:
  std::uint32_t max_frame_bytes_;
  std::string buffer_;
  std::deque<std::string> ready_;
  bool failed_ = false;
};

}  // namespace rover
