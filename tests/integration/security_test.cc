// The link no one else can use (docs/security.md): TLS 1.3 with client certificates, the role from
// the certificate, refusals logged with their reasons, and the hazards of a peer that misbehaves
// below the protocol (silent sockets, frozen readers, floods).
#include <atomic>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include "common/framing/frame_codec.h"
#include "ground_station/link/rover_link.h"
#include "tests/support/loopback_server.h"
#include "tests/support/raw_client.h"
#include "tests/support/test_pki.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

using testing::GetTestPki;
using testing::LoopbackServer;
using testing::RawClient;
using testing::TestLinkOptions;
using testing::WaitFor;

proto::Command Drive(double m) {
  proto::Command c;
  c.mutable_drive_forward()->set_distance_m(m);
  return c;
}

// What the server logged, from a ring buffer sink on the default logger.
class LogCapture {
 public:
  LogCapture() : sink_(std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(20000)) {
    spdlog::default_logger()->sinks().push_back(sink_);
  }
  ~LogCapture() {
    auto& sinks = spdlog::default_logger()->sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
  }
  int Count(const std::string& needle) const {
    int n = 0;
    for (const std::string& line : sink_->last_formatted()) n += line.find(needle) != std::string::npos;
    return n;
  }

 private:
  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_;
};

TEST(SecurityTest, ACommanderCertificateConnectsOverTlsAndCommands) {
  LoopbackServer server;
  RoverLink link(TestLinkOptions(server.port(), "commander"));
  ASSERT_TRUE(link.Connect().ok()) << link.state_detail();
  const proto::Welcome w = link.welcome();
  EXPECT_TRUE(w.tls());
  EXPECT_EQ(w.peer_identity(), "commander");
  EXPECT_EQ(w.certificate_role(), proto::ROLE_COMMANDER);
  EXPECT_EQ(w.role(), proto::ROLE_COMMANDER);
  auto ack = link.Execute(Drive(0.2), 10.0);
  ASSERT_TRUE(ack.ok()) << ack.status().message();
  EXPECT_EQ(ack->state(), proto::ACK_COMPLETED);
}

TEST(SecurityTest, AnObserverCertificateMayStopAndNothingElseWhateverItAsks) {
  LoopbackServer server;
  RoverLink observer(TestLinkOptions(server.port(), "observer", /*request_authority=*/true,
                                     /*observer_certificate=*/true));
  ASSERT_TRUE(observer.Connect().ok()) << observer.state_detail();
  EXPECT_EQ(observer.welcome().certificate_role(), proto::ROLE_OBSERVER);
  EXPECT_EQ(observer.welcome().role(), proto::ROLE_OBSERVER) << "asked for authority and got it";
  for (proto::Command c : {Drive(0.2), [] {
         proto::Command t;
         t.mutable_take_authority()->set_force(true);
         return t;
       }()}) {
    auto ack = observer.Execute(c, 5.0);
    ASSERT_TRUE(ack.ok()) << ack.status().message();
    EXPECT_EQ(ack->state(), proto::ACK_REJECTED);
    EXPECT_EQ(ack->reason(), proto::REASON_ROLE_FORBIDS) << ack->message();
  }
  proto::Command stop;
  stop.mutable_stop();
  auto stopped = observer.Execute(stop, 5.0);
  ASSERT_TRUE(stopped.ok());
  EXPECT_EQ(stopped->state(), proto::ACK_COMPLETED);
  EXPECT_DOUBLE_EQ(server.state().Snapshot().odometer_m, 0.0);
}

TEST(SecurityTest, TheServersAllowListOverridesTheCertificatesOu) {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_server()->mutable_tls()->add_commander_names("observer");
  config.mutable_server()->mutable_tls()->add_observer_names("commander");
  LoopbackServer server(config);
  RoverLink demoted(TestLinkOptions(server.port(), "c", true, false));
  ASSERT_TRUE(demoted.Connect().ok());
  EXPECT_EQ(demoted.welcome().certificate_role(), proto::ROLE_OBSERVER);
  RoverLink promoted(TestLinkOptions(server.port(), "o", true, true));
  ASSERT_TRUE(promoted.Connect().ok());
  EXPECT_EQ(promoted.welcome().certificate_role(), proto::ROLE_COMMANDER);
  auto ack = promoted.Execute(Drive(0.2), 10.0);
  ASSERT_TRUE(ack.ok());
  EXPECT_EQ(ack->state(), proto::ACK_COMPLETED) << ack->message();
}

// The count: ROVER_SECURITY_ATTEMPTS=1000 (ctest -L long runs it so); 50 by default.
int Attempts() {
  const char* env = std::getenv("ROVER_SECURITY_ATTEMPTS");
  return env ? std::max(5, std::atoi(env)) : 50;
}

TEST(SecurityTest, RefusedAttemptsNeverGetPastTheHandshakeOrRunACommandAndEachIsLogged) {
  LogCapture log;
  LoopbackServer server;
  RoverLink watcher(TestLinkOptions(server.port(), "watcher", /*request_authority=*/false));
  std::mutex mutex;
  std::vector<std::string> joined;
  watcher.OnEvent([&](const proto::Event& e) {
    std::lock_guard<std::mutex> lock(mutex);
    if (e.text().find("joined") != std::string::npos) joined.push_back(e.text());
  });
  ASSERT_TRUE(watcher.Connect().ok());
  const testing::TestPki& pki = GetTestPki();
  const TlsFiles no_certificate{pki.commander.ca_file, "", ""};
  struct Kind {
    const char* name;
    TlsFiles tls;
    const char* client_sees;  // in the link's reason
  };
  const std::vector<Kind> kinds = {
      {"no-certificate", no_certificate, "client's certificate"},
      {"foreign-ca", pki.foreign_commander, "client's certificate"},
      {"expired", pki.expired_commander, "client's certificate"},
      {"plain-tcp", TlsFiles{}, "closed the connection before the hello"},
  };
  const int attempts = Attempts();
  int past_handshake = 0, observer_commands_run = 0;
  for (int i = 0; i < attempts; ++i) {
    const int k = i % 5;
    if (k < 4) {
      LinkOptions o = TestLinkOptions(server.port(), std::string("attacker-") + kinds[k].name);
      o.tls = kinds[k].tls;
      RoverLink link(o);
      const Status s = link.Connect();
      if (s.ok()) ++past_handshake;
      EXPECT_NE(s.message().find(kinds[k].client_sees), std::string::npos) << kinds[k].name << ": " << s.message();
    } else {
      RoverLink link(TestLinkOptions(server.port(), "attacker-observer", true, true));
      ASSERT_TRUE(link.Connect().ok());
      auto ack = link.Execute(Drive(0.2), 5.0);
      ASSERT_TRUE(ack.ok()) << ack.status().message();
      if (ack->state() != proto::ACK_REJECTED) ++observer_commands_run;
    }
  }
  EXPECT_EQ(past_handshake, 0);
  EXPECT_EQ(observer_commands_run, 0);
  EXPECT_DOUBLE_EQ(server.state().Snapshot().odometer_m, 0.0);
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (const std::string& text : joined) {
      EXPECT_TRUE(text.find("attacker") == std::string::npos || text.find("attacker-observer") != std::string::npos)
          << text;
    }
  }
  // Each refusal is in the server's log with its reason.
  const int per_kind = attempts / 5;
  EXPECT_TRUE(WaitFor([&] { return log.Count("TLS handshake failed") >= 4 * per_kind; }, 5.0))
      << log.Count("TLS handshake failed");
  EXPECT_GE(log.Count("peer did not return a certificate"), per_kind);
  EXPECT_GE(log.Count("unable to get local issuer certificate"), per_kind);
  EXPECT_GE(log.Count("certificate has expired"), per_kind);
  EXPECT_GE(log.Count("wrong version number") + log.Count("http request") + log.Count("packet length too long"),
            per_kind);
  EXPECT_GE(log.Count("an observer's certificate may send stop only"), per_kind);
}

TEST(SecurityTest, PlainTcpIsRefusedOffLoopback) {
  proto::RoverConfig config = testing::TestPlainConfig();
  auto sim = SimRover::Create(config, std::string(ROVER_SOURCE_DIR) + "/deploy");
  ASSERT_TRUE(sim.ok());
  RoverStateStore state((*sim)->start_pose(), config.estimation());
  boost::asio::io_context io;
  RoverServer server(io, config, &(*sim)->hardware(), &state);
  const Status s = server.Listen("0.0.0.0", 0);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("loopback"), std::string::npos) << s.message();
  EXPECT_TRUE(server.Listen("127.0.0.1", 0).ok());
}

// --- hazards below the protocol -------------------------------------------------------------

// A 4-byte header from a stranger must not make the server allocate up to the frame limit.
TEST(SecurityTest, BeforeTheHelloOnlySmallFramesAreRead) {
  LoopbackServer server(testing::TestPlainConfig());
  RawClient raw(server.port());
  ASSERT_TRUE(raw.connected());
  raw.SendBytes(std::string("\x00\x10\x00\x00", 4));  // announces 1 MiB, under the 16 MiB limit
  auto refusal = raw.ReadUntil([](const proto::Envelope& e) { return e.has_refusal(); }, 1.5);
  ASSERT_TRUE(refusal.has_value()) << "the server waited for a 1 MiB hello";
  EXPECT_EQ(refusal->refusal().reason(), proto::REASON_FRAME_TOO_LARGE);
  EXPECT_TRUE(raw.WaitClosed(2.0));
}

TEST(SecurityTest, ConnectionsPastTheSessionCapAreClosedAtOnce) {
  proto::RoverConfig config = testing::TestPlainConfig();
  config.mutable_server()->set_max_sessions(4);
  config.mutable_server()->set_hello_timeout_s(30.0);
  LoopbackServer server(config);
  std::vector<std::unique_ptr<RawClient>> silent;
  for (int i = 0; i < 4; ++i) {
    silent.push_back(std::make_unique<RawClient>(server.port()));
    ASSERT_TRUE(silent.back()->connected());
  }
  ASSERT_TRUE(WaitFor([&] { return server.server().session_count() == 4; }, 3.0));
  RawClient fifth(server.port());
  EXPECT_TRUE(fifth.WaitClosed(2.0)) << "a fifth silent socket was kept";
  EXPECT_EQ(server.server().session_count(), 4u);
}

// A commander that stops reading and goes silent: its link is lost, and the refusal that follows
// sits behind a write that never finishes. The write timeout cuts it off, so it does not keep
// authority (and stop_on_commander_link_loss can act).
TEST(SecurityTest, AFrozenCommanderIsCutOffAndLosesAuthority) {
  proto::RoverConfig config = testing::TestPlainConfig();
  config.mutable_server()->set_write_timeout_s(1.0);
  LoopbackServer server(config);
  RawClient frozen(server.port());
  frozen.SendHello(/*request_authority=*/true);
  ASSERT_TRUE(WaitFor([&] { return server.server().session_count() == 1; }, 2.0));
  // Stereo pairs the frozen peer never reads fill the socket buffers.
  std::atomic<bool> done{false};
  std::thread publisher([&] {
    proto::Envelope pair = NewEnvelope();
    pair.mutable_stereo_pair()->mutable_left()->set_data(std::string(8u << 20, 'p'));
    while (!done) {
      server.server().PublishData(pair);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  const bool cut_off = WaitFor([&] { return server.server().session_count() == 0; }, 6.0);
  done = true;
  publisher.join();
  ASSERT_TRUE(cut_off) << "a frozen commander kept its session";
  LinkOptions o;  // plain TCP, as the server
  o.port = server.port();
  RoverLink next(o);
  ASSERT_TRUE(next.Connect().ok());
  EXPECT_EQ(next.welcome().role(), proto::ROLE_COMMANDER) << "authority was not freed";
}

// The server may allow bigger frames than the link's starting limit; the link takes the welcome's.
TEST(SecurityTest, TheLinkHonoursTheWelcomesFrameLimit) {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_server()->set_max_frame_bytes(32u << 20);
  LoopbackServer server(config);
  LinkOptions o = TestLinkOptions(server.port(), "big");
  ASSERT_EQ(o.max_frame_bytes, 16u << 20);
  RoverLink link(o);
  std::atomic<std::size_t> received{0};
  link.OnData([&](const proto::Envelope& e) {
    if (e.has_stereo_pair()) received = e.stereo_pair().left().data().size();
  });
  ASSERT_TRUE(link.Connect().ok());
  EXPECT_EQ(link.welcome().max_frame_bytes(), 32u << 20);
  proto::Envelope pair = NewEnvelope();
  pair.mutable_stereo_pair()->mutable_left()->set_data(std::string(20u << 20, 'p'));
  server.server().PublishData(pair);
  EXPECT_TRUE(WaitFor([&] { return received.load() == (20u << 20); }, 10.0)) << link.state_detail();
  EXPECT_EQ(link.state(), LinkState::kConnected) << link.state_detail();
}

TEST(SecurityTest, TheWelcomeCarriesTheLatestStateSoAStatusNeedNotWait) {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_server()->set_telemetry_period_s(30.0);  // no periodic telemetry during the test
  LoopbackServer server(config);
  RoverLink link(TestLinkOptions(server.port(), "status"));
  ASSERT_TRUE(link.Connect().ok());
  const auto telemetry = link.latest_telemetry();
  ASSERT_TRUE(telemetry.has_value()) << "no state until the next telemetry period";
  EXPECT_NEAR(telemetry->estimate().x_m(), server.state().Snapshot().T_world_rover.x_m, 1e-9);
}

// A flood of commands from one client is cut down to its rate, told to it alone; stop always goes.
TEST(SecurityTest, ACommandFloodIsRateLimitedForThatClientOnly) {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_server()->set_commands_per_s(5.0);
  config.mutable_server()->set_command_burst(5);
  LoopbackServer server(config);
  RoverLink flood(TestLinkOptions(server.port(), "flood"));
  RoverLink watcher(TestLinkOptions(server.port(), "watcher", false));
  std::atomic<int> watcher_saw_limited{0};
  watcher.OnAck([&](const proto::CommandAck& a) { watcher_saw_limited += a.reason() == proto::REASON_RATE_LIMITED; });
  ASSERT_TRUE(flood.Connect().ok());
  ASSERT_TRUE(watcher.Connect().ok());
  std::vector<std::uint32_t> sequences;
  for (int i = 0; i < 40; ++i) {
    proto::Command take;
    take.mutable_take_authority();
    auto sequence = flood.Send(take);
    ASSERT_TRUE(sequence.ok());
    sequences.push_back(*sequence);
  }
  int limited = 0, completed = 0;
  for (std::uint32_t sequence : sequences) {
    auto ack = flood.AwaitFinal(sequence, 5.0);
    ASSERT_TRUE(ack.has_value());
    limited += ack->reason() == proto::REASON_RATE_LIMITED;
    completed += ack->state() == proto::ACK_COMPLETED;
  }
  EXPECT_GE(limited, 30);
  EXPECT_GE(completed, 5);
  EXPECT_LE(completed, 10);
  proto::Command stop;
  stop.mutable_stop();
  auto stopped = flood.Execute(stop, 5.0);
  ASSERT_TRUE(stopped.ok());
  EXPECT_EQ(stopped->state(), proto::ACK_COMPLETED);
  EXPECT_EQ(watcher_saw_limited.load(), 0);
}

}  // namespace
}  // namespace rover
