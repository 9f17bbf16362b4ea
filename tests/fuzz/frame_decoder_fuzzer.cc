// The frame decoder and the envelope parser on arbitrary bytes: the first byte picks the frame
// limit and the size of the pieces the stream arrives in (TCP may split it anywhere), the rest is
// the stream. Checks, besides "no crash, leak or UB": a failed stream stays failed, no payload is
// over the limit, the payloads account for no more bytes than were fed, and every envelope that
// parses comes back byte for byte through EncodeFrame and a fresh decoder.
#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <google/protobuf/stubs/logging.h>

#include "common/framing/frame_codec.h"

namespace {

void Check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "frame_decoder_fuzzer: violated: %s\n", what);
    std::abort();
  }
}

void CheckRoundTrip(const rover::proto::Envelope& envelope) {
  const std::string frame = rover::EncodeFrame(envelope);
  Check(frame.size() == rover::kFrameHeaderBytes + envelope.ByteSizeLong(), "frame size is header + payload");
  rover::FrameDecoder decoder(rover::kAbsoluteMaxFrameBytes);
  Check(decoder.Feed(frame.data(), frame.size()).ok(), "an encoded frame decodes");
  std::string payload;
  Check(decoder.Next(&payload), "an encoded frame yields one payload");
  Check(payload == frame.substr(rover::kFrameHeaderBytes), "the payload is what was encoded");
  Check(!decoder.Next(&payload), "an encoded frame yields only one payload");
  rover::proto::Envelope again;
  Check(rover::DecodeEnvelope(payload, &again).ok(), "a re-encoded envelope parses");
  Check(again.ByteSizeLong() == envelope.ByteSizeLong(), "a re-encoded envelope keeps its size");
}

}  // namespace

// Protobuf logs every string field of invalid UTF-8 it parses; at thousands of inputs a second
// that is most of the time spent, and says nothing the checks do not.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t control = data[0];
  // Limits from 16 bytes to 512 KiB: the small ones are what inputs reach.
  const std::uint32_t limit = 16u << (control & 0x0f);
  const std::size_t piece = 1 + (control >> 4) * 7;
  const char* stream = reinterpret_cast<const char*>(data + 1);
  const std::size_t stream_size = size - 1;

  rover::FrameDecoder decoder(limit);
  bool failed = false;
  std::size_t fed = 0, accounted = 0;
  std::string payload;
  for (std::size_t offset = 0; offset < stream_size; offset += piece) {
    const std::size_t n = std::min(piece, stream_size - offset);
    const rover::Status status = decoder.Feed(stream + offset, n);
    if (failed) Check(!status.ok(), "a failed stream stays failed");
    if (!status.ok()) {
      failed = true;
      continue;
    }
    fed += n;
    while (decoder.Next(&payload)) {
      Check(payload.size() <= limit, "no payload over the limit");
      accounted += rover::kFrameHeaderBytes + payload.size();
      Check(accounted <= fed, "payloads come from bytes fed");
      rover::proto::Envelope envelope;
      if (rover::DecodeEnvelope(payload, &envelope).ok()) CheckRoundTrip(envelope);
    }
  }
  return 0;
}
