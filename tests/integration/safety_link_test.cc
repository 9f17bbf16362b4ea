// Link loss and fault injection through the server: a manual motion stops within 3.5 s of the
// commander's last message (the protocol's 1 Hz heartbeats, lost after 3 periods), an event says
// what was done; `sim_fault` injects faults into the simulated rover, telemetry lists them, and a
// rover without fault injection refuses them with the reason.
#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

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
using Clock = std::chrono::steady_clock;

// Links to a TLS server present the test PKI's commander (observer) certificate; `plain` links go
// to the plain-TCP servers the hand-written RawClient needs.
LinkOptions Options(std::uint16_t port, const std::string& name, bool authority, bool plain = false) {
  if (!plain) return testing::TestLinkOptions(port, name, authority, /*observer_certificate=*/!authority);
  LinkOptions o;
  o.port = port;
  o.client_name = name;
  o.request_authority = authority;
  o.connect_timeout_s = 3.0;
  return o;
}

proto::Envelope CommandEnvelope(const proto::Command& command) {
  proto::Envelope e = NewEnvelope();
  *e.mutable_command() = command;
  return e;
}

// The deploy configuration's link timing (1 s heartbeats, lost after 3), a drive paced at wall
// clock so it is still running when the link goes.
proto::RoverConfig WallClockConfig() {
  proto::RoverConfig config = testing::TestPlainConfig();  // its commander is a RawClient
  config.mutable_server()->set_heartbeat_period_s(1.0);
  config.mutable_server()->set_heartbeats_until_lost(3);
  config.mutable_sim()->set_real_time_factor(1.0);
  // Homing at wall-clock pace would take a minute and hold the drive in the queue.
  config.mutable_manipulation()->mutable_homing()->set_at_startup(false);
  return config;
}

struct Watcher {
  std::mutex mutex;
  std::vector<proto::Event> events;
  std::optional<proto::CommandAck> final_ack;
  std::optional<Clock::time_point> final_at;
  void Attach(RoverLink& link) {
    link.OnEvent([this](const proto::Event& e) {
      std::lock_guard<std::mutex> lock(mutex);
      events.push_back(e);
    });
    link.OnAck([this](const proto::CommandAck& a) {
      std::lock_guard<std::mutex> lock(mutex);
      if (a.command_name() == "drive_forward" && a.state() >= proto::ACK_COMPLETED && !final_ack) {
        final_ack = a;
        final_at = Clock::now();
      }
    });
  }
  bool HasEvent(const std::string& part) {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& e : events) {
      if (e.text().find(part) != std::string::npos) return true;
    }
    return false;
  }
};

TEST(SafetyLinkTest, AManualDriveStopsWithinThreeAndAHalfSecondsOfTheLastHeartbeat) {
  proto::RoverConfig config = WallClockConfig();
  ASSERT_TRUE(config.server().stop_on_commander_link_loss()) << "deploy/config must stop manual motions";
  LoopbackServer server(config);
  RoverLink observer(Options(server.port(), "observer", false, /*plain=*/true));
  Watcher watcher;
  watcher.Attach(observer);
  ASSERT_TRUE(observer.Connect().ok());

  RawClient commander(server.port());
  commander.SendHello(true);
  ASSERT_TRUE(commander.ReadUntil([](const proto::Envelope& e) { return e.has_welcome(); }, 3.0));
  proto::Command drive;
  drive.set_sequence(1);
  drive.mutable_drive_forward()->set_distance_m(2.0);  // 50 s at 0.04 m/s
  commander.SendEnvelope(CommandEnvelope(drive));
  ASSERT_TRUE(commander.ReadUntil(
      [](const proto::Envelope& e) { return e.has_ack() && e.ack().state() == proto::ACK_EXECUTING; }, 3.0));
  // The last heartbeat lands a fifth of a period after the server's own heartbeat tick (which
  // starts at the welcome): a loss checked only on those ticks would be seen 3.8 s after it. Not
  // a synchronisation: it places the last message in the heartbeat's phase.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  proto::Envelope heartbeat = NewEnvelope();
  heartbeat.mutable_heartbeat()->set_count(1);
  commander.SendEnvelope(heartbeat);
  // From here on the commander is silent.
  const Clock::time_point last_heard = Clock::now();

  ASSERT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> lock(watcher.mutex);
    return watcher.final_ack.has_value();
  }, 6.0)) << "the drive did not stop after the commander fell silent";
  const double stopped_after_s = std::chrono::duration<double>(*watcher.final_at - last_heard).count();
  std::printf("manual drive stopped %.2f s after the commander's last message\n", stopped_after_s);
  EXPECT_LT(stopped_after_s, 3.5);
  EXPECT_GT(stopped_after_s, 2.9);  // not before the link is declared lost
  EXPECT_EQ(watcher.final_ack->state(), proto::ACK_CANCELLED);
  EXPECT_TRUE(WaitFor([&] { return watcher.HasEvent("stopped drive_forward (a manual motion)"); }, 2.0));
  EXPECT_LT(server.sim().hardware().ground_truth->TruePose()->x_m - server.sim().start_pose().x_m, 0.2);
}

TEST(SafetyLinkTest, WithoutTheOptionTheManualDriveCarriesOnAndAnEventSaysSo) {
  proto::RoverConfig config = WallClockConfig();
  config.mutable_server()->set_stop_on_commander_link_loss(false);
  LoopbackServer server(config);
  RoverLink observer(Options(server.port(), "observer", false, /*plain=*/true));
  Watcher watcher;
  watcher.Attach(observer);
  ASSERT_TRUE(observer.Connect().ok());
  RawClient commander(server.port());
  commander.SendHello(true);
  ASSERT_TRUE(commander.ReadUntil([](const proto::Envelope& e) { return e.has_welcome(); }, 3.0));
  proto::Command drive;
  drive.set_sequence(1);
  drive.mutable_drive_forward()->set_distance_m(2.0);
  commander.SendEnvelope(CommandEnvelope(drive));
  EXPECT_TRUE(WaitFor([&] { return watcher.HasEvent("carrying on with drive_forward"); }, 6.0));
  std::lock_guard<std::mutex> lock(watcher.mutex);
  EXPECT_FALSE(watcher.final_ack.has_value());
}

TEST(SafetyLinkTest, SimFaultInjectsAndClearsAndTelemetryListsIt) {
  LoopbackServer server;
  RoverLink link(Options(server.port(), "cli", true));
  ASSERT_TRUE(link.Connect().ok());
  proto::Command inject;
  inject.mutable_sim_fault()->set_kind(proto::FAULT_CAMERA_DROPOUT);
  auto ack = link.Execute(inject, 5.0);
  ASSERT_TRUE(ack.ok()) << ack.status().message();
  EXPECT_EQ(ack->state(), proto::ACK_COMPLETED) << ack->message();
  EXPECT_NE(ack->message().find("camera-dropout"), std::string::npos);
  EXPECT_TRUE(WaitFor([&] {
    auto t = link.latest_telemetry();
    return t && t->faults().active_size() == 1 && t->faults().active(0) == proto::FAULT_CAMERA_DROPOUT;
  }, 3.0));
  // The cameras are out: a look fails with the reason.
  proto::Command look;
  look.mutable_look();
  auto looked = link.Execute(look, 10.0);
  ASSERT_TRUE(looked.ok());
  EXPECT_EQ(looked->state(), proto::ACK_FAILED);
  EXPECT_NE(looked->message().find("dropout"), std::string::npos) << looked->message();

  inject.mutable_sim_fault()->set_clear(true);
  ack = link.Execute(inject, 5.0);
  ASSERT_TRUE(ack.ok());
  EXPECT_EQ(ack->state(), proto::ACK_COMPLETED);
  EXPECT_TRUE(WaitFor([&] {
    auto t = link.latest_telemetry();
    return t && t->has_faults() && t->faults().active_size() == 0;
  }, 3.0));
  EXPECT_TRUE(server.sim().faults().ActiveFaults().empty());
}

TEST(SafetyLinkTest, ARoverThatIsNotSimulatedRefusesFaults) {
  LoopbackServer server;
  // The same server over hardware without fault injection: a real rover's seams.
  RoverHardware hardware = server.sim().hardware();
  hardware.faults = nullptr;
  boost::asio::io_context io;
  RoverStateStore state(server.sim().start_pose());
  RoverServer real(io, testing::TestConfig(), &hardware, &state);
  ASSERT_TRUE(real.Listen("127.0.0.1", 0).ok());
  std::thread runner([&] { io.run(); });
  {
    RoverLink link(Options(real.port(), "cli", true));
    ASSERT_TRUE(link.Connect().ok());
    proto::Command inject;
    inject.mutable_sim_fault()->set_kind(proto::FAULT_STUCK_WHEEL);
    auto ack = link.Execute(inject, 5.0);
    ASSERT_TRUE(ack.ok());
    EXPECT_EQ(ack->state(), proto::ACK_REJECTED);
    EXPECT_EQ(ack->reason(), proto::REASON_NOT_SIMULATED);
    EXPECT_NE(ack->message().find("not simulated"), std::string::npos);
    EXPECT_FALSE(server.sim().faults().Active(proto::FAULT_STUCK_WHEEL));
    auto t = link.latest_telemetry();
    ASSERT_TRUE(WaitFor([&] { return link.latest_telemetry().has_value(); }, 3.0));
    EXPECT_FALSE(link.latest_telemetry()->has_faults());
  }
  real.Stop("test over");
  io.stop();
  runner.join();
}

}  // namespace
}  // namespace rover
