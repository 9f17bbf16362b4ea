// kill -9 of the real rover_server in the middle of a mission: every ack and event a client
// received is in the archive it left, and the archive passes SQLite's integrity check. The loop
// runs ROVER_ARCHIVE_KILLS times (10 by default; the archive_kill_loop_100 test runs 100).
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "ground_station/link/rover_link.h"
#include "rover_server/archive/archive_reader.h"
#include "rover_server/archive/archive_writer.h"
#include "tests/support/child_process.h"
#include "tests/support/test_pki.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

using testing::ChildProcess;
using testing::WaitFor;

int KillCount() {
  const char* env = std::getenv("ROVER_ARCHIVE_KILLS");
  const int n = env ? std::atoi(env) : 0;
  return n > 0 ? n : 10;
}

struct Heard {
  std::mutex mutex;
  std::vector<std::string> acks, events;  // serialized, as the archive holds them
  std::size_t ack_count() {
    std::lock_guard<std::mutex> lock(mutex);
    return acks.size();
  }
};

// One run: start the server on `archive`, command it from a client until the client has heard
// `kill_after_acks` acks, kill -9 it, and return what the client heard.
void RunAndKill(const std::string& archive, std::size_t kill_after_acks, std::uint32_t seed, Heard* heard) {
  const testing::TestPki& pki = testing::GetTestPki();
  ChildProcess server({std::string(ROVER_BIN_DIR) + "/rover_server", "--port", "0", "--log-level", "error",
                       "--real-time", "0", "--archive", archive, "--config",
                       std::string(ROVER_SOURCE_DIR) + "/tests/data/archive/fast_start.textproto", "--world",
                       std::string(ROVER_SOURCE_DIR) + "/tests/data/worlds/flat_test_yard.textproto", "--ca",
                       pki.server.ca_file, "--cert", pki.server.cert_file, "--key", pki.server.key_file});
  const std::string line = server.WaitForLine("listening on", 20.0);
  ASSERT_FALSE(line.empty()) << "rover_server did not start";
  LinkOptions options;
  options.port = static_cast<std::uint16_t>(testing::PortFromListeningLine(line));
  options.client_name = "kill-test";
  options.tls = pki.commander;
  RoverLink link(options);
  link.OnAck([heard](const proto::CommandAck& a) {
    std::lock_guard<std::mutex> lock(heard->mutex);
    heard->acks.push_back(a.SerializeAsString());
  });
  link.OnEvent([heard](const proto::Event& e) {
    std::lock_guard<std::mutex> lock(heard->mutex);
    heard->events.push_back(e.SerializeAsString());
  });
  ASSERT_TRUE(link.Connect().ok());
  // The mission: drives and turns queued faster than they finish, and now and then a rejected one.
  std::atomic<bool> killed{false};
  std::thread commander([&] {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> pick(0, 9);
    while (!killed && link.state() == LinkState::kConnected) {
      proto::Command c;
      const int p = pick(rng);
      if (p < 5) {
        c.mutable_drive_forward()->set_distance_m(0.1);
      } else if (p < 9) {
        c.mutable_rotate()->set_angle_deg(p < 7 ? 15.0 : -15.0);
      } else {
        c.mutable_drive_forward()->set_distance_m(100.0);  // rejected: out of range
      }
      auto sent = link.Send(c);
      if (!sent.ok()) break;
      (void)link.AwaitFinal(*sent, 2.0);
    }
  });
  const bool enough = WaitFor([&] { return heard->ack_count() >= kill_after_acks; }, 20.0);
  server.Signal(SIGKILL);
  killed = true;
  server.Wait(10.0);
  commander.join();
  link.Close();  // no handler runs after this: `heard` is final
  ASSERT_TRUE(enough) << "the client heard only " << heard->ack_count() << " acks";
}

TEST(ArchiveKillTest, KilledMidMissionLosesNoAckOrEventAnyClientReceived) {
  const int kills = KillCount();
  std::mt19937 rng(21);
  std::uniform_int_distribution<std::size_t> after(1, 40);
  const std::string dir = ::testing::TempDir() + "/archive_kill_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::size_t total_acks = 0;
  for (int k = 0; k < kills; ++k) {
    SCOPED_TRACE("kill " + std::to_string(k + 1) + " of " + std::to_string(kills));
    const std::string archive = dir + "/run" + std::to_string(k) + ".rover-archive";
    Heard heard;
    ASSERT_NO_FATAL_FAILURE(RunAndKill(archive, after(rng), static_cast<std::uint32_t>(rng()), &heard));

    auto reader = ArchiveReader::Open(archive);
    ASSERT_TRUE(reader.ok()) << reader.status().message();
    auto integrity = (*reader)->IntegrityCheck();
    ASSERT_TRUE(integrity.ok()) << integrity.status().message();
    EXPECT_EQ(*integrity, "ok");
    std::multiset<std::string> acks, events;
    ASSERT_TRUE((*reader)->ForEach({}, [&](const ArchiveReader::Row& row) {
      if (row.envelope.has_ack()) acks.insert(row.envelope.ack().SerializeAsString());
      if (row.envelope.has_event()) events.insert(row.envelope.event().SerializeAsString());
      return true;
    }).ok());
    std::size_t missing_acks = 0, missing_events = 0;
    for (const std::string& a : heard.acks) {
      auto it = acks.find(a);
      if (it == acks.end()) {
        ++missing_acks;
      } else {
        acks.erase(it);
      }
    }
    for (const std::string& e : heard.events) missing_events += events.count(e) == 0;
    EXPECT_EQ(missing_acks, 0u) << "of " << heard.acks.size() << " acks the client received";
    EXPECT_EQ(missing_events, 0u) << "of " << heard.events.size() << " events the client received";
    total_acks += heard.acks.size();
    if (::testing::Test::HasFailure()) break;
  }
  // A crashed archive is appended to by the next run as any other.
  auto reopened = ArchiveWriter::Open(dir + "/run0.rover-archive", DefaultArchiveOptions(), "after the kill");
  EXPECT_TRUE(reopened.ok()) << reopened.status().message();
  RecordProperty("acks_checked", static_cast<int>(total_acks));
}

}  // namespace
}  // namespace rover
