// The real binaries: rover_server announces its port, rover_cli drives it, exit codes and JSON
// mean what --help says, and SIGTERM shuts the server down cleanly.
#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/net/dev_pki.h"
#include "tests/support/child_process.h"
#include "tests/support/test_pki.h"

namespace rover {
namespace {

using testing::ChildProcess;
using testing::ProcessResult;
using testing::RunProcess;

const std::string kBin = ROVER_BIN_DIR;

// The number that follows `key` in `text` (NaN when absent): enough JSON for these tests.
double NumberAfter(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  return at == std::string::npos ? std::nan("") : std::strtod(text.c_str() + at + key.size(), nullptr);
}

class CliProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // The flat test yard: the rover starts at (0.5, 3.0) facing east with nothing to hit. Its
    // archive goes to a folder of this test's own, so no earlier run's state comes back.
    archive_dir_ = (std::filesystem::temp_directory_path() /
                    ("cli_process_archive_" + std::to_string(getpid()) + "_" +
                     ::testing::UnitTest::GetInstance()->current_test_info()->name()))
                       .string();
    std::filesystem::remove_all(archive_dir_);
    server_ = std::make_unique<ChildProcess>(std::vector<std::string>{
        kBin + "/rover_server", "--port", "0", "--log-level", "warn", "--archive-dir", archive_dir_, "--world",
        std::string(ROVER_SOURCE_DIR) + "/tests/data/worlds/flat_test_yard.textproto"});
    const std::string line = server_->WaitForLine("listening on", 10.0);
    ASSERT_FALSE(line.empty()) << "rover_server did not announce its port";
    port_ = std::to_string(testing::PortFromListeningLine(line));
    ASSERT_NE(port_, "0");
  }
  ProcessResult Cli(std::vector<std::string> args) {
    std::vector<std::string> argv{kBin + "/rover_cli", "--port", port_};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunProcess(argv, 60.0);
  }
  std::string WriteScript(const std::string& text) {
    const auto path = std::filesystem::temp_directory_path() /
                      ("cli_script_" + std::to_string(getpid()) + "_" +
                       ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".txt");
    std::ofstream(path) << text;
    return path.string();
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(archive_dir_);
  }
  std::unique_ptr<ChildProcess> server_;
  std::string port_;
  std::string archive_dir_;
};

TEST_F(CliProcessTest, StatusReportsTheRoverAndExitsZero) {
  const ProcessResult r = Cli({"status"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("rover 'lsr-sim'"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("estimate x="), std::string::npos) << r.out;
}

TEST_F(CliProcessTest, DriveAndRotateCompleteAndMoveThePose) {
  ProcessResult r = Cli({"drive", "forward", "0.4"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("COMPLETED"), std::string::npos) << r.out;
  r = Cli({"rotate", "90"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = Cli({"--json", "status"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The test yard's start (0.5, 3.0, facing east), then 0.4 m east: the estimate is odometry,
  // exact; the truth (the simulator's slip) is somewhere short of it.
  EXPECT_NEAR(NumberAfter(r.out, "\"estimate\":{\"x_m\":"), 0.9, 1e-9) << r.out;
  EXPECT_NEAR(NumberAfter(r.out, "\"odometer_m\":"), 0.4, 1e-9) << r.out;
  const double truth_x = NumberAfter(r.out, "\"ground_truth\":{\"x_m\":");
  EXPECT_GT(truth_x, 0.7);
  EXPECT_LT(truth_x, 0.91);
}

TEST_F(CliProcessTest, JsonOutputCarriesTheFinalAck) {
  const ProcessResult r = Cli({"--json", "rotate", "-10"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"step\":\"rotate -10\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"state\":\"ACK_COMPLETED\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"progress_pct\":100"), std::string::npos) << r.out;
}

TEST_F(CliProcessTest, SimFaultInjectsShowsInStatusFailsALookAndClears) {
  ProcessResult r = Cli({"sim", "fault", "camera-dropout"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("injected camera-dropout"), std::string::npos) << r.out;
  r = Cli({"status"});
  EXPECT_NE(r.out.find("faults: camera-dropout"), std::string::npos) << r.out;
  r = Cli({"look"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("dropout"), std::string::npos) << r.out;
  r = Cli({"sim", "fault", "camera-dropout", "--clear"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("cleared camera-dropout; active faults: none"), std::string::npos) << r.out;
  r = Cli({"sim", "fault", "gremlins"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown fault"), std::string::npos) << r.err;
}

TEST_F(CliProcessTest, ARejectedCommandExitsOneWithTheReason) {
  const ProcessResult r = Cli({"drive", "forward", "50"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("REJECTED"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("REASON_OUT_OF_RANGE"), std::string::npos) << r.out;
}

// --observe connects with the development PKI's observer certificate: the server takes the role
// from it, so a drive is refused for the role, not merely for the authority.
TEST_F(CliProcessTest, AnObserverIsRejectedButCanStop) {
  ProcessResult r = Cli({"--observe", "drive", "forward", "0.2"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("REASON_ROLE_FORBIDS"), std::string::npos) << r.out;
  r = Cli({"--observe", "stop"});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}

TEST_F(CliProcessTest, UsageErrorsExitTwoWithoutConnecting) {
  EXPECT_EQ(Cli({"drvie", "forward", "1"}).exit_code, 2);
  EXPECT_EQ(Cli({"drive", "sideways", "1"}).exit_code, 2);
  EXPECT_EQ(Cli({"drive", "forward", "one"}).exit_code, 2);
  EXPECT_EQ(Cli({}).exit_code, 2);
  const ProcessResult help = RunProcess({kBin + "/rover_cli", "--help"}, 10.0);
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("script FILE"), std::string::npos);
}

// With no --ca/--cert/--key both sides use the development PKI (made on first use); the status
// says who the rover takes this client for.
TEST_F(CliProcessTest, StatusSaysTheLinkIsTlsAndWhoThisClientIs) {
  ProcessResult r = Cli({"status"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("(commander, TLS as commander)"), std::string::npos) << r.out;
  r = Cli({"--observe", "status"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("(observer, TLS as observer)"), std::string::npos) << r.out;
}

// A certificate the rover's CA did not sign: exit 3, the reason in one line.
TEST_F(CliProcessTest, ARefusedCertificateIsExitThreeWithTheReasonInOneLine) {
  const testing::TestPki& foreign = testing::GetTestPki();  // another CA than var/pki's
  const ProcessResult r = Cli({"--ca", DevPkiDir() + "/ca.crt", "--cert", foreign.commander.cert_file, "--key",
                               foreign.commander.key_file, "status"});
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  EXPECT_NE(r.err.find("refused this client's certificate"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST_F(CliProcessTest, NoServerExitsThree) {
  const ProcessResult r = RunProcess({kBin + "/rover_cli", "--port", "1", "--connect-timeout", "2", "status"}, 20.0);
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("cannot reach the rover"), std::string::npos) << r.err;
}

TEST_F(CliProcessTest, ScriptRunsInOrderAndStopsAtTheFirstFailure) {
  const std::string script = WriteScript(
      "# a short mission\n"
      "drive forward 0.2   # first leg\n"
      "\n"
      "rotate 10\n"
      "drive forward 99\n"
      "rotate 10\n");
  const ProcessResult r = Cli({"script", script});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("drive forward 0.2: COMPLETED"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rotate 10: COMPLETED"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("drive forward 99: REJECTED"), std::string::npos) << r.out;
  // The last line never ran: exactly one rotate completed.
  EXPECT_EQ(r.out.find("rotate 10: COMPLETED"), r.out.rfind("rotate 10: COMPLETED"));
  EXPECT_NE(r.err.find("script stopped at 'drive forward 99'"), std::string::npos) << r.err;
}

TEST_F(CliProcessTest, AScriptWithABadLineRunsNothing) {
  const std::string script = WriteScript("drive forward 0.2\nfly 3\n");
  const ProcessResult r = Cli({"script", script});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: unknown command 'fly'"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("COMPLETED"), std::string::npos) << r.out;
}

TEST_F(CliProcessTest, WatchPrintsTelemetryAndStopsAtCount) {
  const ProcessResult r = Cli({"--json", "--count", "3", "watch"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  // Exactly three lines, each one message as a JSON object, and telemetry among them.
  std::vector<std::string> lines;
  std::istringstream in(r.out);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 3u) << r.out;
  int telemetry = 0;
  for (const std::string& line : lines) {
    const bool known = line.rfind("{\"telemetry\":", 0) == 0 || line.rfind("{\"event\":", 0) == 0 ||
                       line.rfind("{\"ack\":", 0) == 0;
    EXPECT_TRUE(known && line.back() == '}') << line;
    telemetry += line.rfind("{\"telemetry\":", 0) == 0;
  }
  EXPECT_GE(telemetry, 1) << r.out;
}

TEST_F(CliProcessTest, TheServersArchiveListsTheCommandsItRan) {
  ASSERT_EQ(Cli({"rotate", "20"}).exit_code, 0);
  ASSERT_EQ(Cli({"drive", "forward", "50"}).exit_code, 1);
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(archive_dir_)) {
    if (entry.path().extension() == ".rover-archive") files.push_back(entry.path());
  }
  ASSERT_EQ(files.size(), 1u) << "one archive file a server run";
  // Read while the server still records into it.
  const ProcessResult r = RunProcess({kBin + "/rover_cli", "--json", "archive", "commands", files[0].string()}, 20.0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"command\":\"rotate\",\"state\":\"COMPLETED\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"command\":\"drive_forward\",\"state\":\"REJECTED\",\"reason\":\"REASON_OUT_OF_RANGE\""),
            std::string::npos)
      << r.out;
}

TEST_F(CliProcessTest, SigtermShutsTheServerDownCleanly) {
  server_->Signal(SIGTERM);
  EXPECT_EQ(server_->Wait(5.0), 0);
}

TEST(ServerCommandLineTest, BadConfigurationExitsTwoWithTheReason) {
  const auto path = std::filesystem::temp_directory_path() / ("bad_config_" + std::to_string(getpid()) + ".textproto");
  std::ofstream(path) << "server { heartbeats_until_lost: 1 }\n";
  const ProcessResult r =
      RunProcess({kBin + "/rover_server", "--port", "0", "--no-archive", "--config", path.string()}, 10.0);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("heartbeats_until_lost"), std::string::npos) << r.err;
  std::filesystem::remove(path);
}

TEST(ServerCommandLineTest, APortInUseExitsThree) {
  ChildProcess first({kBin + "/rover_server", "--port", "0", "--log-level", "warn", "--no-archive"});
  const int port = testing::PortFromListeningLine(first.WaitForLine("listening on", 10.0));
  ASSERT_GT(port, 0);
  const ProcessResult r = RunProcess({kBin + "/rover_server", "--port", std::to_string(port), "--no-archive"}, 10.0);
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.err.find("cannot listen"), std::string::npos) << r.err;
}

TEST(ServerCommandLineTest, AnArchiveThatIsNotOneExitsFourNamingTheFile) {
  const auto path = std::filesystem::temp_directory_path() / ("not_an_archive_" + std::to_string(getpid()) + ".db");
  std::ofstream(path) << std::string(8192, 'x');
  const ProcessResult r = RunProcess({kBin + "/rover_server", "--port", "0", "--archive", path.string()}, 20.0);
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.err.find(path.string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--no-archive"), std::string::npos) << r.err;
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace rover
