// The localization trials through the server's code path: the outputs a user gets (TUM
// trajectories, plots), finite estimates at every step, and the thesis's claim that fusing
// registration with dead reckoning beats dead reckoning alone (table 4.1).
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "common/options/options_loader.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/lab/localization_eval.h"
#include "rover_server/sim/sim_rover.h"

namespace rover {
namespace {

LocalizationEvalOptions RoverOptions(const std::string& trial, std::uint64_t seed) {
  LocalizationEvalOptions options;
  options.trial = trial;
  options.seed = seed;
  options.deploy_dir = std::string(ROVER_SOURCE_DIR) + "/deploy";
  options.config = SimRover::DefaultConfig();
  *options.config.mutable_perception() = DefaultPerceptionOptions();
  *options.config.mutable_estimation() = DefaultEstimationOptions();
  EXPECT_TRUE(LoadLayeredOptions(options.deploy_dir + "/config", {}, &options.config).ok());
  return options;
}

int CountLines(const std::filesystem::path& path) {
  std::ifstream in(path);
  int lines = 0;
  for (std::string line; std::getline(in, line);) lines += line.empty() || line[0] == '#' ? 0 : 1;
  return lines;
}

TEST(LocalizationEvalTest, AShortGoalTrialWritesTrajectoriesAndPlotsAndStaysFinite) {
  LocalizationEvalOptions options = RoverOptions("obstructed", 2);
  options.max_iterations = 15;
  options.out_dir = (std::filesystem::temp_directory_path() / "localization_eval_test").string();
  std::filesystem::remove_all(options.out_dir);
  auto result = RunLocalizationTrial(options);
  ASSERT_TRUE(result.ok()) << result.status().message();
  EXPECT_EQ(result->iterations, 15);
  EXPECT_EQ(result->accepted + result->refused, 15);
  for (const LocalizationStep& step : result->steps) {
    ASSERT_TRUE(step.ekf.IsFinite());
    ASSERT_TRUE(std::isfinite(step.sigma_m));
  }
  EXPECT_GT(result->distance_m, 0.5);
  const std::filesystem::path out(options.out_dir);
  for (const char* name : {"truth.tum", "ekf.tum", "dead_reckoning.tum"}) EXPECT_EQ(CountLines(out / name), 16) << name;
  EXPECT_GT(std::filesystem::file_size(out / "tracks.png"), 10000u);
  EXPECT_GT(std::filesystem::file_size(out / "error.png"), 3000u);
}

TEST(LocalizationEvalTest, FusingRegistrationBeatsDeadReckoningOnTheReactiveTrial) {
  double ekf = 0.0, dead_reckoning = 0.0;
  int fused = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    auto result = RunLocalizationTrial(RoverOptions("reactive", seed));
    ASSERT_TRUE(result.ok()) << result.status().message();
    ekf += result->ekf.mean_m;
    dead_reckoning += result->dead_reckoning.mean_m;
    fused += result->accepted;
    // The drive stays as hard as the thesis's yard: dead reckoning drifts by metres.
    EXPECT_GT(result->dead_reckoning.max_m, 0.8) << seed;
  }
  EXPECT_GT(fused, 30);
  EXPECT_LT(ekf, 0.9 * dead_reckoning) << "EKF " << ekf / 3 << " m against dead reckoning " << dead_reckoning / 3;
}

TEST(LocalizationEvalTest, AnUnknownTrialIsAnErrorThatNamesTheTrials) {
  auto result = RunLocalizationTrial(RoverOptions("moonwalk", 1));
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("reactive"), std::string::npos);
}

}  // namespace
}  // namespace rover
