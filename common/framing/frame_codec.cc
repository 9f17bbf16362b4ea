#include "common/framing/frame_codec.h"

#include <algorithm>
#include <chrono>

namespace rover {

std::uint64_t WallClockMicros() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

proto::Envelope NewEnvelope() {
  proto::Envelope envelope;
  envelope.set_stamp_us(WallClockMicros());
  return envelope;
}

StatusOr<std::string> EncodeFrameChecked(const proto::Envelope& envelope, std::uint32_t max_frame_bytes) {
  // ByteSizeLong is size_t: compared before any narrowing, so a 5 GB envelope cannot wrap into a
  // small header (SerializeToArray takes an int).
  const std::size_t size = envelope.ByteSizeLong();
  const std::size_t limit = std::min<std::size_t>(max_frame_bytes, kAbsoluteMaxFrameBytes);
  if (size > limit) {
    return Status::Error("an envelope of " + std::to_string(size) + " bytes exceeds the frame limit of " +
                         std::to_string(limit));
  }
  std::string frame(kFrameHeaderBytes + size, '\0');
  frame[0] = static_cast<char>((size >> 24) & 0xff);
  frame[1] = static_cast<char>((size >> 16) & 0xff);
  frame[2] = static_cast<char>((size >> 8) & 0xff);
  frame[3] = static_cast<char>(size & 0xff);
  if (!envelope.SerializeToArray(frame.data() + kFrameHeaderBytes, static_cast<int>(size))) {
    return Status::Error("the envelope could not be serialized");
  }
  return frame;
}

std::string EncodeFrame(const proto::Envelope& envelope) {
  StatusOr<std::string> frame = EncodeFrameChecked(envelope, kAbsoluteMaxFrameBytes);
  return frame.ok() ? std::move(frame).value() : std::string();
}

std::uint32_t DecodeFrameLength(const unsigned char header[kFrameHeaderBytes]) {
  return (std::uint32_t{header[0]} << 24) | (std::uint32_t{header[1]} << 16) |
         (std::uint32_t{header[2]} << 8) | std::uint32_t{header[3]};
}

Status DecodeEnvelope(const std::string& payload, proto::Envelope* envelope) {
  if (!envelope->ParseFromString(payload)) {
    return Status::Error("frame of " + std::to_string(payload.size()) +
                         " bytes is not a valid Envelope");
  }
  return Status::Ok();
}

Status FrameDecoder::Feed(const char* data, std::size_t size) {
  if (failed_) return Status::Error("stream already failed");
  buffer_.append(data, size);
  std::size_t offset = 0;
  while (buffer_.size() - offset >= kFrameHeaderBytes) {
    const auto* header = reinterpret_cast<const unsigned char*>(buffer_.data() + offset);
    const std::uint32_t length = DecodeFrameLength(header);
    if (length > max_frame_bytes_) {
      failed_ = true;
      buffer_.clear();
      return Status::Error("frame of " + std::to_string(length) + " bytes exceeds the limit of " +
                           std::to_string(max_frame_bytes_));
    }
    if (buffer_.size() - offset - kFrameHeaderBytes < length) break;
    ready_.emplace_back(buffer_, offset + kFrameHeaderBytes, length);
    offset += kFrameHeaderBytes + length;
  }
  buffer_.erase(0, offset);
  return Status::Ok();
}

bool FrameDecoder::Next(std::string* payload) {
  if (ready_.empty()) return false;
  *payload = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

}  // namespace rover
