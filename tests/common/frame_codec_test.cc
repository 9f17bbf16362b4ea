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

namespace rover {
namespace {

proto::Envelope WithImage(std::size_t bytes) {
  proto::Envelope e = NewEnvelope();
  e.mutable_stereo_pair()->mutable_left()->set_data(std::string(bytes, 'p'));
  return e;
}

TEST(FrameCodecLimitTest, AnEnvelopeOverTheLimitIsRefusedNotFramed) {
  const proto::Envelope e = WithImage(2u << 20);
  const StatusOr<std::string> refused = EncodeFrameChecked(e, 1u << 20);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("exceeds the frame limit"), std::string::npos);
  const StatusOr<std::string> framed = EncodeFrameChecked(e, 4u << 20);
  ASSERT_TRUE(framed.ok());
  const auto* header = reinterpret_cast<const unsigned char*>(framed->data());
  EXPECT_EQ(DecodeFrameLength(header), framed->size() - kFrameHeaderBytes);
}

// Past the absolute limit (and so past anything an int or the peer could take), the unchecked
// encoder gives nothing rather than a frame whose header disagrees with what follows.
TEST(FrameCodecLimitTest, PastTheAbsoluteLimitNoFrameIsMade) {
  const proto::Envelope e = WithImage(kAbsoluteMaxFrameBytes + 16);
  EXPECT_FALSE(EncodeFrameChecked(e).ok());
  EXPECT_TRUE(EncodeFrame(e).empty());
}

}  // namespace
}  // namespace rover
