// rover_lab eval stereo's command line: what it prints for a view and what it refuses.
#include "rover_server/lab/eval_stereo_command.h"

#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>

#include "common/options/options_loader.h"
#include "tests/support/lab_command.h"

namespace rover {
namespace {

// Runs `rover_lab eval stereo ARGS...` in-process; returns the exit code rover_lab would.
int RunEvalStereo(std::vector<std::string> args) {
  CLI::App app;
  CLI::App* eval = app.add_subcommand("eval");
  eval->require_subcommand(1);
  AddEvalStereoCommand(*eval);
  args.insert(args.begin(), {"eval", "stereo"});
  return rover::testing::RunLabCommand(app, std::move(args));
}

TEST(EvalStereoCommandTest, JsonSaysNullWhereAViewHasNoPointToTakeAMedianOf) {
  // The console's approach view has no point at 0.4-0.6 m with the sim preset: its median there
  // is null, not the `nan` that no JSON parser accepts.
  ::testing::internal::CaptureStdout();
  const int code = RunEvalStereo({"--pose", "1.31,1.31,45", "--measured-band", "--options",
                                  DefaultDeployDir() + "/presets/stereo_sim.textproto", "--json"});
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("\"median_error_at_0_5m_m\": null"), std::string::npos) << out;
  EXPECT_EQ(out.find("nan"), std::string::npos) << out;
  EXPECT_NE(out.find("\"maps_with_bad\": "), std::string::npos) << out;
}

TEST(EvalStereoCommandTest, RefusesAMapBeyondTheDrawAndAMapWithGivenPoses) {
  EXPECT_EQ(RunEvalStereo({"--poses", "5", "--map", "5"}), 2);
  EXPECT_EQ(RunEvalStereo({"--map", "1", "--pose", "1,1,0"}), 2);
  EXPECT_EQ(RunEvalStereo({"--map", "-1"}), 2);
}

}  // namespace
}  // namespace rover
