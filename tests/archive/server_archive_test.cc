// The archive behind a running server: what clients saw is what was recorded, the rover's state
// comes back after a restart (and not with --fresh), and a full disk warns and changes nothing else.
#include <fstream>
#include <map>
#include <mutex>

#include <gtest/gtest.h>

#include "ground_station/link/rover_link.h"
#include "rover_server/archive/archive_reader.h"
#include "rover_server/archive/archive_writer.h"
#include "tests/archive/archive_test_util.h"
#include "tests/support/loopback_server.h"
#include "tests/support/test_pki.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

using testing::FreshArchivePath;
using testing::LoopbackServer;
using testing::WaitFor;

LinkOptions Options(std::uint16_t port) {
  LinkOptions o;
  o.port = port;
  o.tls = testing::GetTestPki().commander;
  o.client_name = "archive-test";
  o.connect_timeout_s = 3.0;
  return o;
}

// Everything one client heard, for comparing with the archive.
struct Heard {
  std::mutex mutex;
  std::vector<proto::CommandAck> acks;
  std::vector<proto::Event> events;
  void Attach(RoverLink& link) {
    link.OnAck([this](const proto::CommandAck& a) {
      std::lock_guard<std::mutex> lock(mutex);
      acks.push_back(a);
    });
    link.OnEvent([this](const proto::Event& e) {
      std::lock_guard<std::mutex> lock(mutex);
      events.push_back(e);
    });
  }
  bool HasEvent(const std::string& text) {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& e : events) {
      if (e.text().find(text) != std::string::npos) return true;
    }
    return false;
  }
};

std::unique_ptr<ArchiveWriter> OpenWriter(const std::string& path, proto::ArchiveOptions options = DefaultArchiveOptions()) {
  auto writer = ArchiveWriter::Open(path, options, "test");
  EXPECT_TRUE(writer.ok()) << writer.status().message();
  return writer.ok() ? std::move(writer).value() : nullptr;
}

ServerPersistence Persist(ArchiveWriter* writer, bool restore = true) {
  ServerPersistence p;
  p.recorder = writer;
  p.state = writer;
  p.restore = restore;
  return p;
}

proto::Command Drive(double m) {
  proto::Command c;
  c.mutable_drive_forward()->set_distance_m(m);
  return c;
}

TEST(ServerArchiveTest, EveryAckAndEventTheClientSawIsInTheArchive) {
  const std::string path = FreshArchivePath();
  auto writer = OpenWriter(path);
  ASSERT_TRUE(writer);
  Heard heard;
  {
    LoopbackServer server(testing::TestConfig(), 0, Persist(writer.get()));
    RoverLink link(Options(server.port()));
    heard.Attach(link);
    ASSERT_TRUE(link.Connect().ok());
    for (double m : {0.2, 0.4, 50.0}) ASSERT_TRUE(link.Execute(Drive(m), 20.0).ok());
    proto::Command rotate;
    rotate.mutable_rotate()->set_angle_deg(30.0);
    ASSERT_TRUE(link.Execute(rotate, 20.0).ok());
    proto::Command stop;  // with an event to every client
    stop.mutable_stop();
    ASSERT_TRUE(link.Execute(stop, 20.0).ok());
    LinkOptions observer_options = Options(server.port());
    observer_options.request_authority = false;
    RoverLink observer(observer_options);  // its arrival is an event too
    ASSERT_TRUE(observer.Connect().ok());
    ASSERT_TRUE(WaitFor([&] { return heard.HasEvent("joined as observer"); }, 5.0));
  }
  std::multiset<std::string> archived_acks, archived_events;
  auto reader = ArchiveReader::Open(path);  // the writer is still open: read what is committed
  ASSERT_TRUE(reader.ok()) << reader.status().message();
  ASSERT_TRUE((*reader)->ForEach({}, [&](const ArchiveReader::Row& row) {
    if (row.envelope.has_ack()) archived_acks.insert(row.envelope.ack().SerializeAsString());
    if (row.envelope.has_event()) archived_events.insert(row.envelope.event().SerializeAsString());
    return true;
  }).ok());
  std::lock_guard<std::mutex> lock(heard.mutex);
  ASSERT_GE(heard.acks.size(), 10u);  // QUEUED, EXECUTING..., COMPLETED for three, one REJECTED
  for (const auto& ack : heard.acks) {
    auto it = archived_acks.find(ack.SerializeAsString());
    ASSERT_NE(it, archived_acks.end()) << "not archived: " << ack.ShortDebugString();
    archived_acks.erase(it);
  }
  ASSERT_FALSE(heard.events.empty());
  for (const auto& event : heard.events) {
    EXPECT_TRUE(archived_events.count(event.SerializeAsString())) << "not archived: " << event.ShortDebugString();
  }
  auto commands = (*reader)->Commands();
  ASSERT_TRUE(commands.ok());
  std::map<std::string, int> finals;
  for (const auto& c : *commands) ++finals[c.command + " " + c.state];
  EXPECT_EQ(finals["drive_forward COMPLETED"], 2);
  EXPECT_EQ(finals["drive_forward REJECTED"], 1);
  EXPECT_EQ(finals["rotate COMPLETED"], 1);
  EXPECT_EQ(finals["stop COMPLETED"], 1);
}

// The flat test yard with one 4 cm sample 0.62 m ahead of the rover's start, as arm_commands_test.
proto::RoverConfig ArmConfig() {
  const std::string world = ::testing::TempDir() + "/server_archive_yard.textproto";
  std::ofstream(world)
      << "name: \"arm_yard\"\nsize_x_m: 6\nsize_y_m: 6\nbase_softness: 0.3\nstart_x_m: 0.5\nstart_y_m: 3.0\n"
         "rocks { id: 5 x_m: 1.12 y_m: 3.03 radius_x_m: 0.02 radius_y_m: 0.02 radius_z_m: 0.014 embed_m: 0.003 "
         "sample: true }\n";
  proto::RoverConfig c = testing::TestConfig();
  c.mutable_sim()->set_world_file(world);
  c.mutable_sim()->set_real_time_factor(0.0);
  return c;
}

// The first ack of an image command for `sample_id`: QUEUED when the sample is known, REJECTED
// when it is not. The command is stopped right after, so the test does not wait for the arm.
proto::CommandAck FirstAckForSample(std::uint16_t port, std::uint32_t sample_id, Heard* heard) {
  RoverLink link(Options(port));
  std::mutex mutex;
  std::optional<proto::CommandAck> first;
  link.OnAck([&](const proto::CommandAck& a) {
    std::lock_guard<std::mutex> lock(mutex);
    if (!first && a.command_name() == "image_sample") first = a;
  });
  link.OnEvent([heard](const proto::Event& e) {
    std::lock_guard<std::mutex> lock(heard->mutex);
    heard->events.push_back(e);
  });
  EXPECT_TRUE(link.Connect().ok());
  proto::Command image;
  image.mutable_image_sample()->mutable_target()->set_sample_id(sample_id);
  EXPECT_TRUE(link.Send(image).ok());
  EXPECT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return first.has_value();
  }, 10.0));
  proto::Command stop;
  stop.mutable_stop();
  (void)link.Execute(stop, 5.0);
  std::lock_guard<std::mutex> lock(mutex);
  return first.value_or(proto::CommandAck());
}

TEST(ServerArchiveTest, ADesignatedSampleIsKnownAfterARestartButNotAfterAFreshStart) {
  const std::string path = FreshArchivePath();
  std::uint32_t id = 0;
  {
    auto writer = OpenWriter(path);
    ASSERT_TRUE(writer);
    LoopbackServer server(ArmConfig(), 0, Persist(writer.get()));
    RoverLink link(Options(server.port()));
    ASSERT_TRUE(link.Connect().ok());
    proto::Command designate;
    auto* d = designate.mutable_designate_sample();
    d->mutable_point_rover_m()->set_x_m(0.607);
    d->mutable_point_rover_m()->set_y_m(0.03);
    d->mutable_point_rover_m()->set_z_m(0.014);
    auto designated = link.Execute(designate, 30.0);
    ASSERT_TRUE(designated.ok());
    ASSERT_EQ(designated->state(), proto::ACK_COMPLETED) << designated->message();
    id = designated->arm_result().sample_id();
  }
  {
    auto writer = OpenWriter(path);
    ASSERT_TRUE(writer);
    LoopbackServer server(ArmConfig(), 0, Persist(writer.get()));
    Heard heard;
    const proto::CommandAck ack = FirstAckForSample(server.port(), id, &heard);
    EXPECT_EQ(ack.state(), proto::ACK_QUEUED) << ack.message();
    EXPECT_TRUE(heard.HasEvent("from the previous run: restored 1 known sample")) << "the start-up event";
  }
  {
    auto writer = OpenWriter(path);
    ASSERT_TRUE(writer);
    LoopbackServer server(ArmConfig(), 0, Persist(writer.get(), /*restore=*/false));
    Heard heard;
    const proto::CommandAck ack = FirstAckForSample(server.port(), id, &heard);
    EXPECT_EQ(ack.state(), proto::ACK_REJECTED);
    EXPECT_NE(ack.message().find("no sample"), std::string::npos) << ack.message();
    EXPECT_TRUE(heard.HasEvent("started fresh"));
  }
}

TEST(ServerArchiveTest, AFullDiskWarnsTheOperatorsAndTheRoverKeepsDriving) {
  const std::string path = FreshArchivePath();
  proto::ArchiveOptions options = DefaultArchiveOptions();
  options.set_max_file_bytes(1 << 20);
  auto writer = OpenWriter(path, options);
  ASSERT_TRUE(writer);
  LoopbackServer server(testing::TestConfig(), 0, Persist(writer.get()));
  writer->SetFailureSink([&server](const std::string& why) {
    server.server().PublishEvent(proto::SEVERITY_WARNING_HI, "archive", "recording stopped: " + why);
  });
  RoverLink link(Options(server.port()));
  std::mutex mutex;
  std::vector<proto::Event> warnings;
  link.OnEvent([&](const proto::Event& e) {
    std::lock_guard<std::mutex> lock(mutex);
    if (e.severity() == proto::SEVERITY_WARNING_HI) warnings.push_back(e);
  });
  ASSERT_TRUE(link.Connect().ok());
  // Images fill the 1 MiB "disk", as the cameras' would.
  for (int i = 0; i < 40 && !writer->stats().stopped; ++i) {
    writer->Record(EnvelopeRecorder::Direction::kSent, 0, testing::Blob(proto::Envelope::kStereoPair, 100000, i));
    writer->Flush();
  }
  ASSERT_TRUE(writer->stats().stopped);
  ASSERT_TRUE(WaitFor([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return !warnings.empty();
  }, 5.0));
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_NE(warnings[0].text().find("full"), std::string::npos) << warnings[0].text();
  }
  auto driven = link.Execute(Drive(0.2), 20.0);
  ASSERT_TRUE(driven.ok());
  EXPECT_EQ(driven->state(), proto::ACK_COMPLETED);
}

}  // namespace
}  // namespace rover
