// rover_cli's archive commands on an archive written here: list, export in each format with its
// filters, the command history as JSON lines, and clear failures on bad files and options.
#include "ground_station/cli/archive_commands.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "tests/archive/archive_test_util.h"

namespace rover {
namespace {

using Direction = EnvelopeRecorder::Direction;
using testing::Ack;
using testing::FreshArchivePath;
using testing::Telemetry;

struct Result {
  int code;
  std::string out, err;
};

Result RunCli(const std::vector<std::string>& words, const ArchiveCliOptions& options = {}) {
  std::ostringstream out, err;
  const int code = RunArchiveCommand(words, options, out, err);
  return {code, out.str(), err.str()};
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

class ArchiveCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = FreshArchivePath();
    auto writer = ArchiveWriter::Open(path_, DefaultArchiveOptions(), "test");
    ASSERT_TRUE(writer.ok()) << writer.status().message();
    double now_s = 0.0;
    (*writer)->SetRoverClock([&now_s] { return now_s; });
    for (int i = 0; i < 10; ++i) {
      now_s = i;
      (*writer)->Record(Direction::kSent, 0, Telemetry(i, 0.1 * i));
    }
    now_s = 4.5;
    (*writer)->RecordDurable(Direction::kSent, 0, Ack(1, 1, proto::ACK_QUEUED, 0, "rotate"));
    (*writer)->RecordDurable(Direction::kSent, 0, Ack(1, 1, proto::ACK_COMPLETED, 100, "rotate"));
    proto::Envelope failed = Ack(1, 2, proto::ACK_FAILED, 0, "acquire_sample");
    failed.mutable_ack()->set_reason(proto::REASON_UNREACHABLE);
    failed.mutable_ack()->set_message("out of reach, \"by 3 cm\"");
    (*writer)->RecordDurable(Direction::kSent, 0, failed);
  }
  std::string path_;
};

TEST_F(ArchiveCliTest, CommandsPrintOneJsonObjectALineWithTheFinalState) {
  ArchiveCliOptions options;
  options.json = true;
  const Result r = RunCli({"archive", "commands", path_}, options);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 2u) << r.out;
  EXPECT_EQ(lines[0].rfind("{\"client\":1,\"seq\":1,\"command\":\"rotate\",\"state\":\"COMPLETED\",\"reason\":\"REASON_NONE\"", 0), 0u)
      << lines[0];
  EXPECT_NE(lines[1].find("\"state\":\"FAILED\",\"reason\":\"REASON_UNREACHABLE\""), std::string::npos) << lines[1];
  EXPECT_NE(lines[1].find("\\\"by 3 cm\\\""), std::string::npos) << "quotes escaped: " << lines[1];
}

TEST_F(ArchiveCliTest, ExportFiltersByKindAndRoverTime) {
  ArchiveCliOptions options;
  options.format = "csv";
  options.kind = "telemetry";
  options.from_s = 2.0;
  options.to_s = 5.0;
  const Result r = RunCli({"archive", "export", path_}, options);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 5u) << r.out;  // the header, then t = 2, 3, 4, 5
  EXPECT_EQ(lines[0].rfind("id,wall_us,rover_time_s,direction", 0), 0u);
  EXPECT_NE(lines[1].find(",2.000000,sent,0,telemetry,"), std::string::npos) << lines[1];
  EXPECT_NE(lines[4].find(",5.000000,sent,0,telemetry,"), std::string::npos) << lines[4];

  options.format = "json";
  options.kind = "ack";
  options.from_s.reset();
  options.to_s.reset();
  const Result acks = RunCli({"archive", "export", path_}, options);
  ASSERT_EQ(acks.code, 0) << acks.err;
  ASSERT_EQ(Lines(acks.out).size(), 3u) << acks.out;
  EXPECT_NE(acks.out.find("\"kind\":\"ack\""), std::string::npos);
  EXPECT_NE(acks.out.find("\"command_name\":\"acquire_sample\""), std::string::npos) << acks.out;
}

TEST_F(ArchiveCliTest, TumExportIsThePoseEstimateOneLineATelemetry) {
  ArchiveCliOptions options;
  options.format = "tum";
  const Result r = RunCli({"archive", "export", path_}, options);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 11u);  // a comment, then ten poses
  EXPECT_EQ(lines[0][0], '#');
  EXPECT_EQ(lines[4], "3.000000 0.300000 0.000000 0 0 0 0.000000000 1.000000000");
}

TEST_F(ArchiveCliTest, ListCountsEachKind) {
  ArchiveCliOptions options;
  options.json = true;
  const Result r = RunCli({"archive", "list", path_}, options);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\"envelopes\":13"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("{\"kind\":\"telemetry\",\"count\":10,"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("{\"kind\":\"ack\",\"count\":3,"), std::string::npos) << r.out;
  const Result text = RunCli({"archive", "check", path_});
  EXPECT_EQ(text.code, 0) << text.err;
  EXPECT_NE(text.out.find("integrity ok"), std::string::npos) << text.out;
}

TEST_F(ArchiveCliTest, BadFilesAndOptionsFailWithTheReason) {
  const Result missing = RunCli({"archive", "list", path_ + ".nope"});
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find(path_ + ".nope"), std::string::npos) << missing.err;
  const std::string garbage = FreshArchivePath("_garbage");
  std::ofstream(garbage) << "this is not a database, only text pretending to be one";
  const Result bad = RunCli({"archive", "commands", garbage});
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find(garbage), std::string::npos) << bad.err;
  ArchiveCliOptions options;
  options.format = "xml";
  EXPECT_EQ(RunCli({"archive", "export", path_}, options).code, 2);
  options.format = "json";
  options.kind = "telemetri";
  EXPECT_EQ(RunCli({"archive", "export", path_}, options).code, 2);
  EXPECT_EQ(RunCli({"archive", "lsit", path_}).code, 2);
  EXPECT_EQ(RunCli({"archive", "list"}).code, 2);
}

}  // namespace
}  // namespace rover
