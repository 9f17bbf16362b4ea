// Bad input at the wire: each gets a REJECTED ack or a refusal with a reason, and the server keeps
// serving everyone else.
#include <gtest/gtest.h>

#include "common/framing/frame_codec.h"
#include "ground_station/link/rover_link.h"
#include "tests/support/loopback_server.h"
#include "tests/support/raw_client.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

using testing::LoopbackServer;
using testing::RawClient;
using testing::WaitFor;

bool IsRefusal(const proto::Envelope& e) { return e.has_refusal(); }

// A well-behaved commander alongside the misbehaving peer: it must keep working.
class BadInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    LinkOptions o;  // plain TCP: the raw peers below write the framing by hand
    o.port = server_.port();
    o.client_name = "bystander";
    bystander_ = std::make_unique<RoverLink>(o);
    ASSERT_TRUE(bystander_->Connect().ok());
  }
  void ExpectBystanderStillServed() {
    proto::Command c;
    c.mutable_rotate()->set_angle_deg(10);
    auto ack = bystander_->Execute(c, 10.0);
    ASSERT_TRUE(ack.ok()) << ack.status().message();
    EXPECT_EQ(ack->state(), proto::ACK_COMPLETED);
  }
  std::optional<proto::CommandAck> AckFor(RawClient& raw, std::uint32_t sequence) {
    auto e = raw.ReadUntil([&](const proto::Envelope& e) {
      return e.has_ack() && e.ack().sequence() == sequence && e.ack().state() >= proto::ACK_COMPLETED;
    }, 20.0);
    if (!e) return std::nullopt;
    return e->ack();
  }

  LoopbackServer server_{testing::TestPlainConfig()};
  std::unique_ptr<RoverLink> bystander_;
};

TEST_F(BadInputTest, MalformedFrameIsRefusedAndTheConnectionClosed) {
  RawClient raw(server_.port());
  raw.SendHello(false);
  const std::string garbage("\xff\xff\xff\xff\xff\xff\x01", 7);
  raw.SendBytes(std::string("\0\0\0\x07", 4) + garbage);
  auto refusal = raw.ReadUntil(IsRefusal, 5.0);
  ASSERT_TRUE(refusal.has_value());
  EXPECT_EQ(refusal->refusal().reason(), proto::REASON_MALFORMED);
  EXPECT_TRUE(raw.WaitClosed(3.0));
  ExpectBystanderStillServed();
}

TEST_F(BadInputTest, OversizeFrameIsRefusedBeforeItIsRead) {
  RawClient raw(server_.port());
  raw.SendHello(false);
  raw.SendBytes(std::string("\x7f\xff\xff\xff", 4));  // announces ~2 GiB
  auto refusal = raw.ReadUntil(IsRefusal, 5.0);
  ASSERT_TRUE(refusal.has_value());
  EXPECT_EQ(refusal->refusal().reason(), proto::REASON_FRAME_TOO_LARGE);
  EXPECT_NE(refusal->refusal().message().find("exceeds the limit"), std::string::npos);
  EXPECT_TRUE(raw.WaitClosed(3.0));
  ExpectBystanderStillServed();
}

TEST_F(BadInputTest, VersionMismatchIsRefusedWithBothVersionsNamed) {
  LinkOptions o;
  o.port = server_.port();
  o.protocol_version_override = 2;
  RoverLink future(o);
  const Status status = future.Connect();
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("protocol version mismatch"), std::string::npos) << status.message();
  EXPECT_NE(status.message().find("server speaks 1, client 2"), std::string::npos) << status.message();
  ExpectBystanderStillServed();
}

TEST_F(BadInputTest, ACommandBeforeTheHelloIsAProtocolViolation) {
  RawClient raw(server_.port());
  proto::Envelope e = NewEnvelope();
  e.mutable_command()->set_sequence(1);
  e.mutable_command()->mutable_stop();
  raw.SendEnvelope(e);
  auto refusal = raw.ReadUntil(IsRefusal, 5.0);
  ASSERT_TRUE(refusal.has_value());
  EXPECT_EQ(refusal->refusal().reason(), proto::REASON_PROTOCOL_VIOLATION);
  ExpectBystanderStillServed();
}

TEST_F(BadInputTest, AClientThatNeverSaysHelloIsClosed) {
  RawClient raw(server_.port());  // says nothing; the test hello timeout is 2 s
  auto refusal = raw.ReadUntil(IsRefusal, 5.0);
  ASSERT_TRUE(refusal.has_value());
  EXPECT_EQ(refusal->refusal().reason(), proto::REASON_PROTOCOL_VIOLATION);
  EXPECT_NE(refusal->refusal().message().find("no hello"), std::string::npos);
}

TEST_F(BadInputTest, AnUnknownMessageKindIsIgnoredWithAWarning) {
  RawClient raw(server_.port());
  raw.SendHello(false);
  // Field 99 of Envelope, length-delimited: a kind from a newer protocol.
  const std::string unknown("\x9a\x06\x02hi", 5);
  raw.SendBytes(std::string("\0\0\0\x05", 4) + unknown);
  auto warning = raw.ReadUntil([](const proto::Envelope& e) {
    return e.has_event() && e.event().text().find("does not know") != std::string::npos;
  }, 5.0);
  ASSERT_TRUE(warning.has_value());
  EXPECT_EQ(warning->event().severity(), proto::SEVERITY_WARNING_LO);
  // Still connected: the next command gets its ack.
  proto::Envelope e = NewEnvelope();
  e.mutable_command()->set_sequence(5);
  e.mutable_command()->mutable_stop();
  raw.SendEnvelope(e);
  auto ack = AckFor(raw, 5);
  ASSERT_TRUE(ack.has_value());
  EXPECT_EQ(ack->state(), proto::ACK_COMPLETED);
}

TEST_F(BadInputTest, AnUnknownCommandKindIsRejected) {
  RawClient raw(server_.port());
  raw.SendHello(false);
  proto::Command take;
  take.set_sequence(1);
  take.mutable_take_authority()->set_force(true);
  proto::Envelope e = NewEnvelope();
  *e.mutable_command() = take;
  raw.SendEnvelope(e);
  ASSERT_TRUE(AckFor(raw, 1).has_value());
  proto::Envelope empty = NewEnvelope();
  empty.mutable_command()->set_sequence(2);  // a command with no kind set
  raw.SendEnvelope(empty);
  auto ack = AckFor(raw, 2);
  ASSERT_TRUE(ack.has_value());
  EXPECT_EQ(ack->state(), proto::ACK_REJECTED);
  EXPECT_EQ(ack->reason(), proto::REASON_UNKNOWN_COMMAND);
}

TEST_F(BadInputTest, OutOfRangeArgumentsAreRejectedWithTheLimit) {
  proto::Command c;
  c.mutable_drive_forward()->set_distance_m(std::nan(""));
  auto ack = bystander_->Execute(c, 5.0);
  ASSERT_TRUE(ack.ok()) << ack.status().message();
  EXPECT_EQ(ack->state(), proto::ACK_REJECTED);
  EXPECT_EQ(ack->reason(), proto::REASON_OUT_OF_RANGE);
  c.mutable_rotate()->set_angle_deg(720);
  ack = bystander_->Execute(c, 5.0);
  ASSERT_TRUE(ack.ok()) << ack.status().message();
  EXPECT_EQ(ack->reason(), proto::REASON_OUT_OF_RANGE);
  EXPECT_NE(ack->message().find("360"), std::string::npos) << ack->message();
  EXPECT_TRUE(server_.state().Snapshot().T_world_rover.IsFinite());
}

TEST_F(BadInputTest, ASequenceStillInUseIsRejected) {
  proto::RoverConfig config = testing::TestPlainConfig();
  config.mutable_sim()->set_real_time_factor(50.0);  // 5 s increments take 0.1 s: time to collide
  // The raw client sends no heartbeats: on a busy machine the drive can outlast 3 periods.
  config.mutable_server()->set_heartbeats_until_lost(50);
  LoopbackServer slow_server(config);
  RawClient raw(slow_server.port());
  raw.SendHello(true);
  for (int i = 0; i < 2; ++i) {
    proto::Envelope e = NewEnvelope();
    e.mutable_command()->set_sequence(9);
    e.mutable_command()->mutable_drive_forward()->set_distance_m(0.4);
    raw.SendEnvelope(e);
  }
  auto rejected = raw.ReadUntil([](const proto::Envelope& e) {
    return e.has_ack() && e.ack().state() == proto::ACK_REJECTED;
  }, 20.0);
  ASSERT_TRUE(rejected.has_value());
  EXPECT_EQ(rejected->ack().reason(), proto::REASON_DUPLICATE_SEQUENCE);
  auto completed = AckFor(raw, 9);
  ASSERT_TRUE(completed.has_value());
  EXPECT_EQ(completed->state(), proto::ACK_COMPLETED);
}

}  // namespace
}  // namespace rover
