// The archive as the server writes it: durability of acks, the command history, batching,
// the cap, and the writer's refusals of files it must not append to.
#include "rover_server/archive/archive_writer.h"

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "rover_server/archive/archive_reader.h"
#include "rover_server/archive/archive_schema.h"
#include "tests/archive/archive_test_util.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

using Direction = EnvelopeRecorder::Direction;
using testing::Ack;
using testing::Blob;
using testing::FreshArchivePath;
using testing::Telemetry;

std::unique_ptr<ArchiveWriter> OpenWriter(const std::string& path, proto::ArchiveOptions options = DefaultArchiveOptions()) {
  auto writer = ArchiveWriter::Open(path, options, "test");
  EXPECT_TRUE(writer.ok()) << writer.status().message();
  return writer.ok() ? std::move(writer).value() : nullptr;
}

std::unique_ptr<ArchiveReader> OpenReader(const std::string& path) {
  auto reader = ArchiveReader::Open(path);
  EXPECT_TRUE(reader.ok()) << reader.status().message();
  return reader.ok() ? std::move(reader).value() : nullptr;
}

std::int64_t CountKind(ArchiveReader& reader, const std::string& kind) {
  std::int64_t n = 0;
  ArchiveReader::Filter filter;
  filter.kind = kind;
  EXPECT_TRUE(reader.ForEach(filter, [&](const ArchiveReader::Row&) { return ++n, true; }).ok());
  return n;
}

TEST(ArchiveWriterTest, ADurableAckIsOnDiskWhenRecordDurableReturns) {
  const std::string path = FreshArchivePath();
  proto::ArchiveOptions options = DefaultArchiveOptions();
  options.set_flush_period_s(10.0);  // nothing but the durable request may cause the commit
  auto writer = OpenWriter(path, options);
  ASSERT_TRUE(writer);
  writer->RecordDurable(Direction::kSent, 0, Ack(1, 7, proto::ACK_QUEUED));
  // Another connection, as after a crash: it sees only what was committed.
  auto reader = OpenReader(path);
  ASSERT_TRUE(reader);
  EXPECT_EQ(CountKind(*reader, "ack"), 1);
}

TEST(ArchiveWriterTest, TelemetryWaitsForABatchInsteadOfCommittingEach) {
  const std::string path = FreshArchivePath();
  proto::ArchiveOptions options = DefaultArchiveOptions();
  options.set_flush_period_s(10.0);
  options.set_max_batch(100);
  auto writer = OpenWriter(path, options);
  ASSERT_TRUE(writer);
  for (int i = 0; i < 1000; ++i) writer->Record(Direction::kSent, 0, Telemetry(0.2 * i, 0.01 * i));
  writer->Flush();
  const ArchiveWriter::Stats stats = writer->stats();
  EXPECT_EQ(stats.recorded, 1000u);
  EXPECT_EQ(stats.dropped, 0u);
  EXPECT_LE(stats.commits, 12u) << "one commit per batch of 100, not one per envelope";
  auto reader = OpenReader(path);
  ASSERT_TRUE(reader);
  EXPECT_EQ(CountKind(*reader, "telemetry"), 1000);
}

TEST(ArchiveWriterTest, ACommandsHistoryIsOneRowPerStateWithTheFinalOne) {
  const std::string path = FreshArchivePath();
  {
    auto writer = OpenWriter(path);
    ASSERT_TRUE(writer);
    proto::Envelope command = NewEnvelope();
    command.mutable_command()->set_sequence(3);
    command.mutable_command()->mutable_drive_forward()->set_distance_m(0.4);
    writer->Record(Direction::kReceived, 2, command);
    for (auto [state, pct] : {std::pair{proto::ACK_QUEUED, 0}, {proto::ACK_EXECUTING, 0}, {proto::ACK_EXECUTING, 50},
                              {proto::ACK_EXECUTING, 90}, {proto::ACK_COMPLETED, 100}}) {
      writer->RecordDurable(Direction::kSent, 0, Ack(2, 3, state, pct));
    }
    writer->RecordDurable(Direction::kSent, 0, Ack(2, 4, proto::ACK_REJECTED, 0, "rotate"));
    // The client may use sequence 3 again once it is done: that is a new command.
    writer->RecordDurable(Direction::kSent, 0, Ack(2, 3, proto::ACK_QUEUED));
    writer->RecordDurable(Direction::kSent, 0, Ack(2, 3, proto::ACK_CANCELLED));
  }
  auto reader = OpenReader(path);
  ASSERT_TRUE(reader);
  auto commands = reader->Commands();
  ASSERT_TRUE(commands.ok()) << commands.status().message();
  ASSERT_EQ(commands->size(), 3u);
  EXPECT_EQ((*commands)[0].client_id, 2u);
  EXPECT_EQ((*commands)[0].seq, 3u);
  EXPECT_EQ((*commands)[0].command, "drive_forward");
  EXPECT_EQ((*commands)[0].state, "COMPLETED");
  EXPECT_EQ((*commands)[0].states, (std::vector<std::string>{"QUEUED", "EXECUTING", "COMPLETED"}));
  EXPECT_EQ((*commands)[1].state, "REJECTED");
  EXPECT_EQ((*commands)[1].states, (std::vector<std::string>{"REJECTED"}));
  EXPECT_EQ((*commands)[2].state, "CANCELLED");
  EXPECT_EQ((*commands)[2].states, (std::vector<std::string>{"QUEUED", "CANCELLED"}));
}

TEST(ArchiveWriterTest, AnHourOfMissionStaysUnderTheCapByPruningOldImagesFirst) {
  // An hour at 5 Hz telemetry with a stereo pair and a map every 10 s step, scaled down in bytes
  // (the pruning does not depend on the sizes): pairs of 120 kB, maps of 20 kB, a 16 MiB cap: the maps fit, most images do not.
  const std::string path = FreshArchivePath();
  proto::ArchiveOptions options = DefaultArchiveOptions();
  options.set_cap_bytes(16u << 20);
  constexpr int kSteps = 360;
  {
    auto writer = OpenWriter(path, options);
    ASSERT_TRUE(writer);
    for (int step = 0; step < kSteps; ++step) {
      for (int i = 0; i < 50; ++i) writer->Record(Direction::kSent, 0, Telemetry(10.0 * step + 0.2 * i, step));
      writer->Record(Direction::kSent, 0, Blob(proto::Envelope::kStereoPair, 120000, 10.0 * step));
      writer->Record(Direction::kSent, 0, Blob(proto::Envelope::kTerrainMap, 20000, 10.0 * step));
      if (step % 20 == 0) writer->Flush();  // the real writer keeps up; this one must not drop
    }
    writer->Flush();
    const ArchiveWriter::Stats stats = writer->stats();
    EXPECT_EQ(stats.dropped, 0u);
    EXPECT_LE(stats.bytes, options.cap_bytes());
    EXPECT_GT(stats.pruned_blobs, 0u);
  }
  std::error_code ec;
  const auto file_bytes = std::filesystem::file_size(path, ec);
  ASSERT_FALSE(ec);
  // The cap counts the pages in use, indexes and all; freed pages are reused.
  EXPECT_LT(file_bytes, options.cap_bytes() * 1.02) << file_bytes;
  auto reader = OpenReader(path);
  ASSERT_TRUE(reader);
  auto summary = reader->Summarize();
  ASSERT_TRUE(summary.ok());
  std::map<std::string, ArchiveReader::KindSummary> by_kind;
  for (const auto& k : summary->kinds) by_kind[k.kind] = k;
  EXPECT_EQ(by_kind["telemetry"].count, 50 * kSteps);
  EXPECT_EQ(by_kind["telemetry"].pruned, 0);
  EXPECT_EQ(by_kind["stereo_pair"].count, kSteps);       // every row stays, with or without its bytes
  EXPECT_GT(by_kind["stereo_pair"].pruned, kSteps / 2);   // most old images went...
  EXPECT_EQ(by_kind["terrain_map"].pruned, 0);            // ...and no map had to
  // The newest image keeps its bytes.
  ArchiveReader::Filter images;
  images.kind = "stereo_pair";
  bool last_pruned = true;
  ASSERT_TRUE(reader->ForEach(images, [&](const ArchiveReader::Row& row) { return last_pruned = row.pruned, true; }).ok());
  EXPECT_FALSE(last_pruned);
}

TEST(ArchiveWriterTest, AFullDiskStopsRecordingOnceAndCallersCarryOn) {
  const std::string path = FreshArchivePath();
  proto::ArchiveOptions options = DefaultArchiveOptions();
  options.set_max_file_bytes(512 << 10);  // SQLite reports SQLITE_FULL past it, as a full disk does
  auto writer = OpenWriter(path, options);
  ASSERT_TRUE(writer);
  std::atomic<int> failures{0};
  std::string why;
  writer->SetFailureSink([&](const std::string& w) {
    why = w;
    ++failures;
  });
  for (int i = 0; i < 40 && !writer->stats().stopped; ++i) {
    writer->Record(Direction::kSent, 0, Blob(proto::Envelope::kStereoPair, 50000, i));
    writer->RecordDurable(Direction::kSent, 0, Ack(1, i + 1, proto::ACK_COMPLETED));
  }
  ASSERT_TRUE(writer->stats().stopped) << "512 KiB should not hold 2 MB of images";
  // The sink is told from the writer's thread just after recording stops.
  ASSERT_TRUE(testing::WaitFor([&] { return failures > 0; }, 5.0));
  EXPECT_NE(why.find("full"), std::string::npos) << why;
  EXPECT_NE(why.find(path), std::string::npos) << why;
  // Once stopped, a durable record returns at once instead of waiting for a commit.
  writer->RecordDurable(Direction::kSent, 0, Ack(1, 99, proto::ACK_COMPLETED));
  EXPECT_FALSE(writer->Save("k", "v").ok());
  writer.reset();
  EXPECT_EQ(failures, 1);
  auto reader = OpenReader(path);
  ASSERT_TRUE(reader);
  auto check = reader->IntegrityCheck();
  ASSERT_TRUE(check.ok());
  EXPECT_EQ(*check, "ok");
}

TEST(ArchiveWriterTest, StateIsKeptAcrossReopeningAndCopiedToAnotherArchive) {
  const std::string first = FreshArchivePath("_first"), second = FreshArchivePath("_second");
  {
    auto writer = OpenWriter(first);
    ASSERT_TRUE(writer);
    ASSERT_TRUE(writer->Save("rover", std::string("\0bytes\xff", 7)).ok());
    ASSERT_TRUE(writer->Save("rover", "newer").ok());
    ASSERT_TRUE(writer->Save("world_map", "map").ok());
  }
  {
    auto writer = OpenWriter(first);
    ASSERT_TRUE(writer);
    EXPECT_EQ(writer->Load("rover").value_or(""), "newer");
    EXPECT_FALSE(writer->Load("nothing").has_value());
  }
  auto writer = OpenWriter(second);
  ASSERT_TRUE(writer);
  auto copied = writer->ImportStateFrom(first);
  ASSERT_TRUE(copied.ok()) << copied.status().message();
  EXPECT_EQ(*copied, 2);
  EXPECT_EQ(writer->Load("world_map").value_or(""), "map");
}

TEST(ArchiveWriterTest, AnOlderSchemaIsMigratedAndKeepsItsRows) {
  const std::string path = FreshArchivePath();
  {
    SqliteDb db;
    ASSERT_TRUE(db.Open(path, SqliteDb::Mode::kReadWriteCreate).ok());
    ASSERT_TRUE(MigrateArchive(db, 1).ok());
    ASSERT_TRUE(db.Exec("INSERT INTO runs(started_wall_us, server_name) VALUES(1, 'old');"
                        "INSERT INTO envelopes(run_id, wall_us, rover_time_s, direction, client_id, kind, bytes, body)"
                        " VALUES(1, 1, 0.5, 1, 0, 'heartbeat', 0, x'')").ok());
    auto version = ReadSchemaVersion(db);
    ASSERT_TRUE(version.ok());
    ASSERT_EQ(*version, 1);
  }
  {
    auto writer = OpenWriter(path);
    ASSERT_TRUE(writer);
    EXPECT_TRUE(writer->Save("rover", "x").ok()) << "schema 2's state table";
  }
  auto reader = OpenReader(path);
  ASSERT_TRUE(reader);
  EXPECT_EQ(reader->schema_version(), kArchiveSchemaVersion);
  EXPECT_EQ(CountKind(*reader, "heartbeat"), 1);
}

TEST(ArchiveWriterTest, ANewerSchemaIsReadButNeverWritten) {
  const std::string path = FreshArchivePath();
  { OpenWriter(path)->RecordDurable(Direction::kSent, 0, Ack(1, 1, proto::ACK_QUEUED)); }
  {
    SqliteDb db;
    ASSERT_TRUE(db.Open(path, SqliteDb::Mode::kReadWriteCreate).ok());
    ASSERT_TRUE(db.Exec("PRAGMA user_version = 9").ok());
  }
  auto writer = ArchiveWriter::Open(path, DefaultArchiveOptions(), "test");
  ASSERT_FALSE(writer.ok());
  EXPECT_NE(writer.status().message().find(path), std::string::npos) << writer.status().message();
  EXPECT_NE(writer.status().message().find("newer"), std::string::npos) << writer.status().message();
  auto reader = OpenReader(path);
  ASSERT_TRUE(reader);
  EXPECT_NE(reader->note().find("newer"), std::string::npos);
  EXPECT_EQ(CountKind(*reader, "ack"), 1);
}

TEST(ArchiveWriterTest, NotAnArchiveIsRefusedWithTheFilesName) {
  const std::string garbage = FreshArchivePath("_garbage");
  std::ofstream(garbage) << std::string(5000, 'x');
  for (const std::string& message :
       {ArchiveWriter::Open(garbage, DefaultArchiveOptions(), "t").status().message(),
        ArchiveReader::Open(garbage).status().message(),
        ArchiveReader::Open(garbage + ".missing").status().message()}) {
    EXPECT_NE(message.find(garbage), std::string::npos) << message;
  }
  // Another application's database is not appended to either.
  const std::string other = FreshArchivePath("_other");
  {
    SqliteDb db;
    ASSERT_TRUE(db.Open(other, SqliteDb::Mode::kReadWriteCreate).ok());
    ASSERT_TRUE(db.Exec("CREATE TABLE t(x)").ok());
  }
  const Status refused = ArchiveWriter::Open(other, DefaultArchiveOptions(), "t").status();
  EXPECT_NE(refused.message().find("not a rover archive"), std::string::npos) << refused.message();
}

TEST(ArchiveWriterTest, ATruncatedArchiveIsRefusedWithTheFilesName) {
  const std::string path = FreshArchivePath();
  {
    auto writer = OpenWriter(path);
    ASSERT_TRUE(writer);
    for (int i = 0; i < 2000; ++i) writer->Record(Direction::kSent, 0, Telemetry(i, i));
  }  // closed: the WAL is checkpointed into the file
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size / 2);
  auto reader = ArchiveReader::Open(path);
  if (reader.ok()) {
    // SQLite may open a truncated file; reading it must then fail, naming the file.
    const Status s = (*reader)->ForEach({}, [](const ArchiveReader::Row&) { return true; });
    auto check = (*reader)->IntegrityCheck();
    EXPECT_TRUE(!s.ok() || !check.ok() || *check != "ok");
    if (!s.ok()) EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
  } else {
    EXPECT_NE(reader.status().message().find(path), std::string::npos) << reader.status().message();
  }
  const auto writer = ArchiveWriter::Open(path, DefaultArchiveOptions(), "t");
  ASSERT_FALSE(writer.ok());
  EXPECT_NE(writer.status().message().find(path), std::string::npos) << writer.status().message();
}

TEST(ArchiveWriterTest, OptionsOutOfRangeAreRefused) {
  EXPECT_TRUE(ValidateArchiveOptions(DefaultArchiveOptions()).ok());
  proto::ArchiveOptions o = DefaultArchiveOptions();
  o.set_cap_bytes(0);
  EXPECT_FALSE(ValidateArchiveOptions(o).ok());
  o = DefaultArchiveOptions();
  o.set_flush_period_s(std::nan(""));
  EXPECT_FALSE(ValidateArchiveOptions(o).ok());
  o = DefaultArchiveOptions();
  o.set_max_queued(3);
  EXPECT_FALSE(ValidateArchiveOptions(o).ok());
}

}  // namespace
}  // namespace rover
