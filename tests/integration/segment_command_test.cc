// The segment command through the server and the link: the blobs with their 3-D locations and
// interest in the final ack, a located sample designated under an id a routine can use, the cache's
// record surviving a restart, and plain soil giving "no sample", not a phantom one.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "ground_station/link/rover_link.h"
#include "rover_server/manipulation/cache_file.h"
#include "tests/support/loopback_server.h"
#include "tests/support/test_pki.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

using testing::LoopbackServer;

LinkOptions Options(std::uint16_t port) {
  LinkOptions o;
  o.port = port;
  o.tls = testing::GetTestPki().commander;
  o.client_name = "segment-test";
  o.request_authority = true;
  o.connect_timeout_s = 3.0;
  return o;
}

// The rover at (0.5, 3.0) facing east; `rocks` in world coordinates.
std::string Yard(const std::string& name, const std::string& rocks) {
  const std::string path = ::testing::TempDir() + "/" + name + ".textproto";
  std::ofstream out(path);
  out << "name: \"" << name << "\"\nsize_x_m: 6\nsize_y_m: 6\nbase_softness: 0.3\nstart_x_m: 0.5\nstart_y_m: 3.0\n"
      << "sun { azimuth_deg: 140 elevation_deg: 50 }\n" << rocks;
  return path;
}

proto::RoverConfig Config(const std::string& world, const std::string& cache_file = "") {
  proto::RoverConfig c = testing::TestConfig();
  c.mutable_sim()->set_world_file(world);
  if (!cache_file.empty()) c.mutable_manipulation()->set_cache_record_file(cache_file);
  return c;
}

proto::Command SegmentCommand() {
  proto::Command c;
  c.mutable_segment();
  return c;
}

// A 4 cm sample 0.5 m ahead of the rover, in the middle of the arm's workspace.
const char* kSampleAhead =
    "rocks { id: 5 x_m: 1.0 y_m: 3.03 radius_x_m: 0.02 radius_y_m: 0.018 radius_z_m: 0.014 embed_m: 0.003 sample: "
    "true }\n";

TEST(SegmentCommandTest, ASampleAheadComesBackLocatedAndDesignated) {
  LoopbackServer server(Config(Yard("segment_sample", kSampleAhead)));
  RoverLink link(Options(server.port()));
  ASSERT_TRUE(link.Connect().ok());
  auto ack = link.Execute(SegmentCommand(), 30.0);
  ASSERT_TRUE(ack.ok()) << ack.status().message();
  ASSERT_EQ(ack->state(), proto::ACK_COMPLETED) << ack->message();
  ASSERT_TRUE(ack->has_segment_result());
  const proto::SegmentResult& r = ack->segment_result();
  int samples = 0;
  for (const proto::SampleBlob& b : r.blobs()) {
    if (!b.not_located_reason().empty()) continue;
    ++samples;
    EXPECT_TRUE(b.located());
    // The stone's top, seen from above the front wheels: about 0.5 m ahead, on the ground.
    EXPECT_NEAR(b.p_rover_m().x(), 0.5, 0.04);
    EXPECT_NEAR(b.p_rover_m().y(), 0.03, 0.03);
    EXPECT_NEAR(b.p_rover_m().z(), 0.015, 0.03);
    EXPECT_NEAR(b.interest(), 1.0, 1e-9);  // the cache is empty
    EXPECT_TRUE(b.interesting());
    EXPECT_GT(b.catalog_id(), 0u);
  }
  EXPECT_EQ(samples, 1) << ack->message();
  EXPECT_FALSE(r.kept_points_png().empty());  // the console's overlays
  EXPECT_NE(ack->message().find("interest 1.00"), std::string::npos) << ack->message();
  // The telemetry lists the designated sample for the console, in the world frame: the stone at
  // (1.0, 3.03), with what segmentation measured of it.
  std::uint32_t id = 0;
  for (const proto::SampleBlob& b : r.blobs()) id = std::max(id, b.catalog_id());
  std::optional<proto::CachedSampleRecord> listed;
  ASSERT_TRUE(testing::WaitFor([&] {
    auto t = link.latest_telemetry();
    if (!t) return false;
    for (const auto& d : t->designated_samples()) {
      if (d.sample_id() == id) listed = d;
    }
    return listed.has_value();
  }, 10.0)) << "sample " << id << " is not in the telemetry's designated samples";
  EXPECT_NEAR(listed->found_world_m().x(), 1.0, 0.04);
  EXPECT_NEAR(listed->found_world_m().y(), 3.03, 0.03);
  EXPECT_GT(listed->area_px(), 0u);
  EXPECT_GT(listed->diameter_m(), 0.0);
  EXPECT_GT(listed->h() + listed->v() + listed->d(), 0.0);
}

TEST(SegmentCommandTest, PlainSoilCompletesWithNoSample) {
  LoopbackServer server(Config(Yard("segment_soil", "")));
  RoverLink link(Options(server.port()));
  ASSERT_TRUE(link.Connect().ok());
  proto::Command c = SegmentCommand();
  c.mutable_segment()->set_skip_stage_images(true);
  auto ack = link.Execute(c, 30.0);
  ASSERT_TRUE(ack.ok());
  ASSERT_EQ(ack->state(), proto::ACK_COMPLETED) << ack->message();
  EXPECT_NE(ack->message().find("no sample in the workspace"), std::string::npos) << ack->message();
  for (const proto::SampleBlob& b : ack->segment_result().blobs()) EXPECT_FALSE(b.not_located_reason().empty());
  EXPECT_TRUE(ack->segment_result().kept_points_png().empty());
}

TEST(SegmentCommandTest, ASegmentedSampleIsAcquiredAndItsRecordSurvivesARestart) {
  const std::string dir = ::testing::TempDir() + "/segment_state";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string cache_file = dir + "/sample_cache.lsrcache";
  const std::string world = Yard("segment_acquire", kSampleAhead);
  std::uint32_t id = 0;
  {
    LoopbackServer server(Config(world, cache_file));
    RoverLink link(Options(server.port()));
    ASSERT_TRUE(link.Connect().ok());
    auto ack = link.Execute(SegmentCommand(), 30.0);
    ASSERT_TRUE(ack.ok());
    ASSERT_EQ(ack->state(), proto::ACK_COMPLETED) << ack->message();
    for (const proto::SampleBlob& b : ack->segment_result().blobs()) {
      if (b.catalog_id() != 0) id = b.catalog_id();
    }
    ASSERT_GT(id, 0u) << ack->message();
    proto::Command acquire;
    acquire.mutable_acquire_sample()->mutable_target()->set_sample_id(id);
    auto acquired = link.Execute(acquire, 60.0);
    ASSERT_TRUE(acquired.ok());
    ASSERT_EQ(acquired->state(), proto::ACK_COMPLETED) << acquired->message();
    // The telemetry now carries the sample in the cache's record, with its signature, area and
    // where it was found, and no longer among the designated ones. (A telemetry sent between the
    // deposit and the record's details may show it bare: the acquire's ack comes after both.)
    std::optional<proto::Telemetry> seen;
    ASSERT_TRUE(testing::WaitFor([&] {
      auto t = link.latest_telemetry();
      if (t && t->sample_cache().samples_size() == 1 && t->sample_cache().samples(0).area_px() > 0) seen = *t;
      return seen.has_value();
    }, 10.0)) << "no telemetry with the cached sample's record";
    const proto::CachedSampleRecord& cached = seen->sample_cache().samples(0);
    EXPECT_EQ(cached.sample_id(), id);
    EXPECT_GT(cached.area_px(), 0u);
    EXPECT_GT(cached.h() + cached.v() + cached.d(), 0.0);
    EXPECT_NEAR(cached.found_world_m().x(), 1.0, 0.04);
    EXPECT_GT(seen->sample_cache().used_m3(), 0.0);
    EXPECT_GT(seen->sample_cache().volume_m3(), seen->sample_cache().used_m3());
    for (const auto& d : seen->designated_samples()) EXPECT_NE(d.sample_id(), id) << "a cached sample is still listed as designated";
  }
  // The record on disk holds what segmentation measured of it.
  auto record = ReadCacheFile(cache_file);
  ASSERT_TRUE(record.ok()) << record.status().message();
  ASSERT_EQ(record->samples_size(), 1);
  EXPECT_EQ(record->samples(0).sample_id(), id);
  EXPECT_GT(record->samples(0).area_px(), 0u);
  EXPECT_GT(record->samples(0).h() + record->samples(0).v() + record->samples(0).d(), 0.0);
  EXPECT_GT(record->used_m3(), 0.0);
  // A new server on the same state: the cache is back in its telemetry, and new designations do
  // not reuse the cached sample's id.
  LoopbackServer restarted(Config(world, cache_file));
  RoverLink link(Options(restarted.port()));
  ASSERT_TRUE(link.Connect().ok());
  ASSERT_TRUE(testing::WaitFor([&] {
    auto t = link.latest_telemetry();
    return t && t->arm().cached_sample_ids_size() == 1 && t->arm().cached_sample_ids(0) == id &&
           t->arm().cache_fill_fraction() > 0.0;
  }, 10.0));
  proto::Command designate;
  designate.mutable_designate_sample()->mutable_point_rover_m()->set_x_m(0.5);
  auto designated = link.Execute(designate, 10.0);
  ASSERT_TRUE(designated.ok());
  ASSERT_EQ(designated->state(), proto::ACK_COMPLETED) << designated->message();
  EXPECT_GT(designated->arm_result().sample_id(), id);
}

}  // namespace
}  // namespace rover
