#include "common/framing/frame_codec.h"

#include <gtest/gtest.h>

namespace rover {
namespace {

proto::Envelope SampleEnvelope() {
  proto::Envelope envelope = NewEnvelope();
  envelope.mutable_command()->set_sequence(42);
  envelope.mutable_command()->mutable_drive_forward()->set_distance_m(0.2);
  return envelope;
}

TEST(FrameCodecTest, HeaderIsBigEndianPayloadLength) {
  const proto::Envelope envelope = SampleEnvelope();
  const std::string frame = EncodeFrame(envelope);
  ASSERT_GE(frame.size(), kFrameHeaderBytes);
  const std::size_t payload = frame.size() - kFrameHeaderBytes;
  EXPECT_EQ(DecodeFrameLength(reinterpret_cast<const unsigned char*>(frame.data())), payload);
  EXPECT_EQ(static_cast<unsigned char>(frame[0]), (payload >> 24) & 0xff);
  EXPECT_EQ(static_cast<unsigned char>(frame[3]), payload & 0xff);
  EXPECT_EQ(payload, envelope.ByteSizeLong());
}

TEST(FrameCodecTest, NewEnvelopeIsStamped) {
  const std::uint64_t before = WallClockMicros();
  const proto::Envelope envelope = NewEnvelope();
  EXPECT_GE(envelope.stamp_us(), before);
  EXPECT_LE(envelope.stamp_us(), WallClockMicros());
}

TEST(FrameCodecTest, DecoderReassemblesFramesFedByteByByte) {
  std::string stream;
  for (int i = 0; i < 3; ++i) {
    proto::Envelope e = SampleEnvelope();
    e.mutable_command()->set_sequence(i + 1);
    stream += EncodeFrame(e);
  }
  FrameDecoder decoder;
  std::vector<proto::Envelope> decoded;
  for (char c : stream) {
    ASSERT_TRUE(decoder.Feed(&c, 1).ok());
    std::string payload;
    while (decoder.Next(&payload)) {
      proto::Envelope e;
      ASSERT_TRUE(DecodeEnvelope(payload, &e).ok());
      decoded.push_back(e);
    }
  }
  ASSERT_EQ(decoded.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(decoded[i].command().sequence(), static_cast<unsigned>(i + 1));
}

TEST(FrameCodecTest, DecoderRefusesAnOversizeHeaderAndStaysFailed) {
  FrameDecoder decoder(1024);
  const unsigned char header[4] = {0, 0, 0x04, 0x01};  // 1025 bytes announced
  const Status status = decoder.Feed(reinterpret_cast<const char*>(header), 4);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("exceeds the limit"), std::string::npos);
  const std::string ok_frame = EncodeFrame(SampleEnvelope());
  EXPECT_FALSE(decoder.Feed(ok_frame.data(), ok_frame.size()).ok());
}

TEST(FrameCodecTest, GarbagePayloadIsReportedNotParsed) {
  proto::Envelope envelope;
  const std::string garbage("\xff\xff\xff\xff\xff\x01\x02", 7);
  const Status status = DecodeEnvelope(garbage, &envelope);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("not a valid Envelope"), std::string::npos);
}

}  // namespace
}  // namespace rover
