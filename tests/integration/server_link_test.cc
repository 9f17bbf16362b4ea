// The server and the link library together on loopback: handshake, the command life cycle,
// authority, heartbeats, link loss in both directions, and a slow client.
#include <algorithm>
#include <arpa/inet.h>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <Eigen/Core>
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

// `tls` false: plain TCP, for the servers on TestPlainConfig that a RawClient talks to.
LinkOptions Options(std::uint16_t port, const std::string& name, bool authority = true, bool tls = true) {
  LinkOptions o = testing::TestLinkOptions(port, name, authority);
  if (!tls) o.tls = {};
  return o;
}

proto::Command Drive(double m) {
  proto::Command c;
  c.mutable_drive_forward()->set_distance_m(m);
  return c;
}

class AckLog {
 public:
  void Add(const proto::CommandAck& a) {
    std::lock_guard<std::mutex> lock(mutex_);
    acks_.push_back(a);
  }
  std::vector<proto::CommandAck> Of(std::uint32_t client, std::uint32_t sequence) const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<proto::CommandAck> out;
    for (const auto& a : acks_) {
      if (a.client_id() == client && a.sequence() == sequence) out.push_back(a);
    }
    return out;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<proto::CommandAck> acks_;
};

TEST(ServerLinkTest, FirstClientCommandsLaterClientsObserve) {
  LoopbackServer server;
  RoverLink a(Options(server.port(), "a")), b(Options(server.port(), "b"));
  ASSERT_TRUE(a.Connect().ok());
  ASSERT_TRUE(b.Connect().ok());
  EXPECT_EQ(a.welcome().role(), proto::ROLE_COMMANDER);
  EXPECT_EQ(b.welcome().role(), proto::ROLE_OBSERVER);
  EXPECT_NE(a.welcome().client_id(), b.welcome().client_id());
  EXPECT_EQ(a.welcome().protocol_version(), proto::PROTOCOL_VERSION_CURRENT);
  ASSERT_TRUE(WaitFor([&] {
    auto t = b.latest_telemetry();
    return t && t->commander_client_id() == a.welcome().client_id() && t->connected_clients() == 2;
  }, 3.0));
}

TEST(ServerLinkTest, DriveRunsThroughTheLifeCycleAndMovesThePose) {
  LoopbackServer server;
  RoverLink link(Options(server.port(), "a"));
  AckLog log;
  link.OnAck([&](const proto::CommandAck& a) { log.Add(a); });
  ASSERT_TRUE(link.Connect().ok());
  const double x0 = server.state().Snapshot().T_world_rover.x_m;
  auto ack = link.Execute(Drive(0.4), 10.0);
  ASSERT_TRUE(ack.ok()) << ack.status().message();
  EXPECT_EQ(ack->state(), proto::ACK_COMPLETED) << ack->message();
  const auto acks = log.Of(link.welcome().client_id(), ack->sequence());
  ASSERT_GE(acks.size(), 3u);
  EXPECT_EQ(acks.front().state(), proto::ACK_QUEUED);
  EXPECT_EQ(acks[1].state(), proto::ACK_EXECUTING);
  EXPECT_EQ(acks.back().state(), proto::ACK_COMPLETED);
  EXPECT_EQ(acks.back().command_name(), "drive_forward");
  EXPECT_NEAR(server.state().Snapshot().T_world_rover.x_m - x0, 0.4, 1e-9);
  ASSERT_TRUE(WaitFor([&] {
    auto t = link.latest_telemetry();
    return t && std::abs(t->estimate().x_m() - x0 - 0.4) < 1e-6 && t->odometer_m() > 0.39;
  }, 3.0));
}

TEST(ServerLinkTest, ObserversAreRejectedButMayStopTheRover) {
  LoopbackServer server;
  RoverLink commander(Options(server.port(), "commander"));
  RoverLink observer(Options(server.port(), "observer", false));
  ASSERT_TRUE(commander.Connect().ok());
  ASSERT_TRUE(observer.Connect().ok());
  auto rejected = observer.Execute(Drive(0.2), 5.0);
  ASSERT_TRUE(rejected.ok());
  EXPECT_EQ(rejected->state(), proto::ACK_REJECTED);
  EXPECT_EQ(rejected->reason(), proto::REASON_NO_AUTHORITY);
  EXPECT_NE(rejected->message().find("commander"), std::string::npos) << rejected->message();
  proto::Command stop;
  stop.mutable_stop();
  auto stopped = observer.Execute(stop, 5.0);
  ASSERT_TRUE(stopped.ok());
  EXPECT_EQ(stopped->state(), proto::ACK_COMPLETED);
}

TEST(ServerLinkTest, TakingAuthorityWithForceMovesCommandToTheTaker) {
  LoopbackServer server;
  RoverLink first(Options(server.port(), "first")), second(Options(server.port(), "second"));
  ASSERT_TRUE(first.Connect().ok());
  ASSERT_TRUE(second.Connect().ok());
  proto::Command polite;
  polite.mutable_take_authority();
  auto refused = second.Execute(polite, 5.0);
  ASSERT_TRUE(refused.ok());
  EXPECT_EQ(refused->state(), proto::ACK_REJECTED);
  proto::Command force;
  force.mutable_take_authority()->set_force(true);
  auto taken = second.Execute(force, 5.0);
  ASSERT_TRUE(taken.ok());
  EXPECT_EQ(taken->state(), proto::ACK_COMPLETED);
  auto drove = second.Execute(Drive(0.2), 10.0);
  ASSERT_TRUE(drove.ok()) << drove.status().message();
  EXPECT_EQ(drove->state(), proto::ACK_COMPLETED);
  auto refused_drive = first.Execute(Drive(0.2), 5.0);
  ASSERT_TRUE(refused_drive.ok()) << refused_drive.status().message();
  EXPECT_EQ(refused_drive->reason(), proto::REASON_NO_AUTHORITY);
}

TEST(ServerLinkTest, EveryClientSeesEveryAckAndEvent) {
  LoopbackServer server;
  RoverLink commander(Options(server.port(), "commander"));
  RoverLink watcher(Options(server.port(), "watcher", false));
  AckLog log;
  std::atomic<int> events{0};
  watcher.OnAck([&](const proto::CommandAck& a) { log.Add(a); });
  watcher.OnEvent([&](const proto::Event&) { ++events; });
  ASSERT_TRUE(watcher.Connect().ok());
  ASSERT_TRUE(commander.Connect().ok());  // its joining is an event the watcher sees
  auto ack = commander.Execute(Drive(0.2), 10.0);
  ASSERT_TRUE(ack.ok());
  ASSERT_TRUE(WaitFor([&] {
    auto seen = log.Of(commander.welcome().client_id(), ack->sequence());
    return !seen.empty() && seen.back().state() == proto::ACK_COMPLETED;
  }, 3.0));
  EXPECT_GE(events.load(), 1);
}

TEST(ServerLinkTest, HeartbeatsArriveAtTheConfiguredPeriod) {
  LoopbackServer server(testing::TestPlainConfig());  // heartbeat period 0.2 s in tests
  const double period_s = server.config().server().heartbeat_period_s();
  ASSERT_GT(period_s, 0.0);
  RawClient raw(server.port());
  ASSERT_TRUE(raw.connected());
  raw.SendHello();
  // Judged by the server's own stamps on its heartbeats, not by when this process got round to
  // reading them: a loaded machine delays the reading, not the stamps' spacing. Counted in order,
  // answered each time (so the link stays up), with a wait bounded far above the period.
  std::vector<std::uint64_t> stamps_us;
  std::vector<std::uint64_t> counts;
  while (stamps_us.size() < 8) {
    auto e = raw.ReadUntil([](const proto::Envelope& m) { return m.has_heartbeat(); }, 20 * period_s + 5.0);
    ASSERT_TRUE(e.has_value()) << "no heartbeat after " << stamps_us.size();
    stamps_us.push_back(e->stamp_us());
    counts.push_back(e->heartbeat().count());
    proto::Envelope beat = NewEnvelope();
    beat.mutable_heartbeat()->set_count(stamps_us.size());
    raw.SendEnvelope(beat);
  }
  std::vector<double> gaps_s;
  for (std::size_t i = 1; i < stamps_us.size(); ++i) {
    EXPECT_EQ(counts[i], counts[i - 1] + 1) << "heartbeat " << i;
    gaps_s.push_back(1e-6 * static_cast<double>(stamps_us[i] - stamps_us[i - 1]));
  }
  std::sort(gaps_s.begin(), gaps_s.end());
  // A timer never fires early (a little slack for the wall clock the stamps are in); late by a
  // period or more only when the server is starved, which the median rides out.
  EXPECT_GE(gaps_s.front(), 0.9 * period_s);
  EXPECT_LE(gaps_s[gaps_s.size() / 2], 1.5 * period_s);
}

TEST(ServerLinkTest, ASilentClientIsCutOffAsLinkLostAndOthersAreTold) {
  LoopbackServer server(testing::TestPlainConfig());
  RoverLink watcher(Options(server.port(), "watcher", false, false));
  std::mutex mutex;
  std::vector<std::string> texts;
  watcher.OnEvent([&](const proto::Event& e) {
    std::lock_guard<std::mutex> lock(mutex);
    texts.push_back(e.text());
  });
  ASSERT_TRUE(watcher.Connect().ok());
  RawClient silent(server.port());
  silent.SendHello();
  // Never answer: after 3 heartbeat periods (0.6 s) of silence the server gives up.
  auto refusal = silent.ReadUntil([](const proto::Envelope& e) { return e.has_refusal(); }, 3.0);
  ASSERT_TRUE(refusal.has_value());
  EXPECT_EQ(refusal->refusal().reason(), proto::REASON_LINK_LOST);
  EXPECT_TRUE(silent.WaitClosed(2.0));
  EXPECT_TRUE(WaitFor([&] { return server.server().session_count() == 1; }, 2.0));
  EXPECT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& t : texts) {
      if (t.find("lost") != std::string::npos) return true;
    }
    return false;
  }, 2.0));
  EXPECT_EQ(watcher.state(), LinkState::kConnected);
}

// A server that welcomes and then says nothing more, to see the link notice.
proto::Welcome MuteWelcome() {
  proto::Welcome w;
  w.set_protocol_version(proto::PROTOCOL_VERSION_CURRENT);
  w.set_client_id(1);
  w.set_heartbeat_period_s(0.2);
  w.set_heartbeats_until_lost(3);
  w.set_max_frame_bytes(1u << 20);
  return w;
}

class MuteServer {
 public:
  explicit MuteServer(proto::Welcome said = MuteWelcome()) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
    listen(fd_, 1);
    socklen_t len = sizeof(addr);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    thread_ = std::thread([this, said] {
      client_ = accept(fd_, nullptr, nullptr);
      proto::Envelope welcome = NewEnvelope();
      *welcome.mutable_welcome() = said;
      const std::string frame = EncodeFrame(welcome);
      send(client_, frame.data(), frame.size(), MSG_NOSIGNAL);
    });
  }
  ~MuteServer() {
    thread_.join();
    close(client_);
    close(fd_);
  }
  std::uint16_t port() const { return port_; }

 private:
  int fd_ = -1, client_ = -1;
  std::uint16_t port_ = 0;
  std::thread thread_;
};

TEST(ServerLinkTest, TheLinkNoticesASilentServer) {
  MuteServer mute;
  RoverLink link(Options(mute.port(), "link", true, false));
  ASSERT_TRUE(link.Connect().ok());
  ASSERT_TRUE(WaitFor([&] { return link.state() == LinkState::kDisconnected; }, 3.0));
  EXPECT_NE(link.state_detail().find("link lost"), std::string::npos) << link.state_detail();
  EXPECT_FALSE(link.Send(Drive(0.2)).ok());
}

// The welcome's heartbeat period drives the link's timer and its loss test: one the link cannot
// live with (a microsecond would spin, NaN or an hour would never notice a loss) ends the attempt
// with the reason, instead of being taken as given.
TEST(ServerLinkTest, TheLinkRefusesAWelcomeWithAnUnusableHeartbeatPeriod) {
  for (double period : {1e-6, 0.0, std::nan(""), 3600.0}) {
    proto::Welcome w = MuteWelcome();
    w.set_heartbeat_period_s(period);
    MuteServer mute(w);
    RoverLink link(Options(mute.port(), "link", true, false));
    const Status status = link.Connect();
    ASSERT_FALSE(status.ok()) << "period " << period;
    EXPECT_NE(status.message().find("heartbeat period"), std::string::npos) << status.message();
  }
}

TEST(ServerLinkTest, TheLinkReconnectsByItselfWhenTheServerReturns) {
  auto server = std::make_unique<LoopbackServer>();
  const std::uint16_t port = server->port();
  LinkOptions options = Options(port, "console");
  options.auto_reconnect = true;
  options.reconnect_delay_s = 0.1;
  RoverLink link(options);
  link.Start();
  ASSERT_TRUE(WaitFor([&] { return link.state() == LinkState::kConnected; }, 3.0));
  server.reset();
  ASSERT_TRUE(WaitFor([&] { return link.state() != LinkState::kConnected; }, 3.0));
  // A new server on the same port (reuse_address lets it bind at once).
  LoopbackServer again(testing::TestConfig(), port);
  EXPECT_TRUE(WaitFor([&] { return link.state() == LinkState::kConnected; }, 5.0)) << link.state_detail();
}

TEST(ServerLinkTest, ASlowReaderDoesNotStallOtherClients) {
  proto::RoverConfig config = testing::TestPlainConfig();
  config.mutable_server()->set_telemetry_period_s(0.002);  // flood the slow reader
  LoopbackServer server(config);
  RawClient slow(server.port());
  slow.SendHello(false);  // then never reads (it keeps heartbeating so it is not "lost")
  RoverLink link(Options(server.port(), "fast", true, false));
  std::atomic<int> telemetry{0};
  link.OnTelemetry([&](const proto::Telemetry&) { ++telemetry; });
  ASSERT_TRUE(link.Connect().ok());
  std::atomic<bool> done{false};
  std::thread heartbeat([&] {
    for (int i = 0; !done; ++i) {
      proto::Envelope beat = NewEnvelope();
      beat.mutable_heartbeat()->set_count(i);
      slow.SendEnvelope(beat);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  for (int i = 0; i < 10; ++i) {
    auto ack = link.Execute(Drive(0.2), 5.0);
    ASSERT_TRUE(ack.ok()) << ack.status().message();
    EXPECT_EQ(ack->state(), proto::ACK_COMPLETED);
    // The fast client keeps hearing telemetry while the slow one's queue is full: counted, not
    // timed, so a loaded machine slows it without failing it.
    const int before = telemetry.load();
    ASSERT_TRUE(WaitFor([&] { return telemetry.load() > before; }, 5.0)) << "no telemetry after drive " << i;
    EXPECT_EQ(link.state(), LinkState::kConnected);
  }
  done = true;
  heartbeat.join();
}

TEST(ServerLinkTest, LookPublishesTheStereoPairTerrainMapWorldMapAndSkyImage) {
  LoopbackServer server;
  RoverLink link(Options(server.port(), "a"));
  std::mutex mutex;
  std::map<int, proto::Envelope> seen;
  link.OnData([&](const proto::Envelope& e) {
    std::lock_guard<std::mutex> lock(mutex);
    seen[e.body_case()] = e;
  });
  ASSERT_TRUE(link.Connect().ok());
  proto::Command look;
  look.mutable_look();
  auto ack = link.Execute(look, 30.0);
  ASSERT_TRUE(ack.ok()) << ack.status().message();
  EXPECT_EQ(ack->state(), proto::ACK_COMPLETED) << ack->message();
  ASSERT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return seen.size() >= 4;
  }, 10.0));
  std::lock_guard<std::mutex> lock(mutex);
  const proto::StereoPair& pair = seen[proto::Envelope::kStereoPair].stereo_pair();
  EXPECT_EQ(pair.left().width(), 256u);
  EXPECT_EQ(pair.left().height(), 243u);
  EXPECT_EQ(pair.left().encoding(), proto::Image::ENCODING_PNG);
  const proto::TerrainMapData& map = seen[proto::Envelope::kTerrainMap].terrain_map();
  EXPECT_EQ(map.frame_id(), pair.frame_id());
  EXPECT_EQ(map.points_xyz_m_size() % 3, 0);
  EXPECT_EQ(map.pixels_uv_size() / 2, map.points_xyz_m_size() / 3);
  for (float v : map.points_xyz_m()) EXPECT_TRUE(std::isfinite(v));
  EXPECT_TRUE(seen.count(proto::Envelope::kWorldMap));
  EXPECT_GT(seen[proto::Envelope::kSkyImage].sky_image().image().width(), 0u);
}

// Thesis 2.4: the scientist picks a sample in the images. A click on the rock in the left image
// of the latest pair comes back as a rover-frame point where the terrain map has the rock; a
// stale frame, a pixel outside the image and a rover that moved since the pair are refused with
// the reason.
TEST(ServerLinkTest, DesignationByClickTriangulatesThePixelOfTheLatestPair) {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_sim()->set_world_file(std::string(ROVER_SOURCE_DIR) + "/tests/data/worlds/rock_ahead_yard.textproto");
  LoopbackServer server(config);
  RoverLink link(Options(server.port(), "a"));
  std::mutex mutex;
  proto::TerrainMapData map;
  link.OnData([&](const proto::Envelope& e) {
    std::lock_guard<std::mutex> lock(mutex);
    if (e.has_terrain_map()) map = e.terrain_map();
  });
  ASSERT_TRUE(link.Connect().ok());
  proto::Command look;
  look.mutable_look();
  auto looked = link.Execute(look, 30.0);
  ASSERT_TRUE(looked.ok()) << looked.status().message();
  ASSERT_EQ(looked->state(), proto::ACK_COMPLETED) << looked->message();
  ASSERT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return map.frame_id() != 0;
  }, 10.0));
  proto::TerrainMapData seen;
  {
    std::lock_guard<std::mutex> lock(mutex);
    seen = map;
  }
  // The map's point nearest the rock's middle in the image (the rock is straight ahead).
  ASSERT_GT(seen.pixels_uv_size(), 0) << "the terrain map found nothing on the rock";
  int best = 0;
  double best_d = 1e9;
  for (int i = 0; i < seen.pixels_uv_size() / 2; ++i) {
    const double d = std::hypot(seen.pixels_uv(2 * i) - 128.0, seen.pixels_uv(2 * i + 1) - 150.0);
    if (d < best_d) best_d = d, best = i;
  }
  const double u = seen.pixels_uv(2 * best), v = seen.pixels_uv(2 * best + 1);
  const Eigen::Vector3d mapped(seen.points_xyz_m(3 * best), seen.points_xyz_m(3 * best + 1), seen.points_xyz_m(3 * best + 2));

  auto designate = [&](std::uint64_t frame, double cu, double cv) {
    proto::Command c;
    proto::StereoClick* click = c.mutable_designate_sample()->mutable_left_click();
    click->set_frame_id(frame);
    click->set_u_px(cu);
    click->set_v_px(cv);
    return link.Execute(c, 60.0);
  };
  auto ack = designate(seen.frame_id(), u, v);
  ASSERT_TRUE(ack.ok()) << ack.status().message();
  ASSERT_EQ(ack->state(), proto::ACK_COMPLETED) << ack->message();
  ASSERT_TRUE(ack->has_arm_result());
  EXPECT_GT(ack->arm_result().sample_id(), 0u);
  const auto& t = ack->arm_result().target_rover_m();
  const Eigen::Vector3d located(t.x_m(), t.y_m(), t.z_m());
  EXPECT_LT((located - mapped).norm(), 0.01) << ack->message();
  // The rock is 0.7 m ahead of the rover's centre and stands above the ground.
  EXPECT_NEAR(located.x(), 0.7, 0.15);
  EXPECT_GT(located.z(), 0.01);

  auto stale = designate(seen.frame_id() + 1, u, v);
  ASSERT_TRUE(stale.ok());
  EXPECT_EQ(stale->state(), proto::ACK_FAILED);
  EXPECT_NE(stale->message().find("not the latest"), std::string::npos) << stale->message();
  auto outside = designate(seen.frame_id(), 900, v);
  ASSERT_TRUE(outside.ok());
  EXPECT_EQ(outside->state(), proto::ACK_FAILED);
  EXPECT_NE(outside->message().find("outside"), std::string::npos) << outside->message();
  proto::Command nan_click;
  nan_click.mutable_designate_sample()->mutable_left_click()->set_u_px(std::nan(""));
  auto rejected = link.Execute(nan_click, 10.0);
  ASSERT_TRUE(rejected.ok());
  EXPECT_EQ(rejected->state(), proto::ACK_REJECTED);

  proto::Command drive;
  drive.mutable_rotate()->set_angle_deg(10.0);
  auto rotated = link.Execute(drive, 30.0);
  ASSERT_TRUE(rotated.ok()) << rotated.status().message();
  ASSERT_EQ(rotated->state(), proto::ACK_COMPLETED) << rotated->message();
  auto moved = designate(seen.frame_id(), u, v);
  ASSERT_TRUE(moved.ok());
  EXPECT_EQ(moved->state(), proto::ACK_FAILED);
  EXPECT_NE(moved->message().find("moved"), std::string::npos) << moved->message();
}

TEST(ServerLinkTest, StoppingTheServerTellsClientsWhy) {
  LoopbackServer server;
  RoverLink link(Options(server.port(), "a"));
  ASSERT_TRUE(link.Connect().ok());
  server.server().Stop("maintenance window");
  ASSERT_TRUE(WaitFor([&] { return link.state() == LinkState::kDisconnected; }, 3.0));
  EXPECT_NE(link.state_detail().find("maintenance window"), std::string::npos) << link.state_detail();
}

}  // namespace
}  // namespace rover
