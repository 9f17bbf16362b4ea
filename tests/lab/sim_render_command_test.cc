#include "rover_server/lab/sim_render_command.h"

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/options/options_loader.h"
#include "tests/support/lab_command.h"

namespace rover {
namespace {

// Runs `rover_lab sim render ARGS...` in-process; returns the exit code rover_lab would.
int RunSimRender(std::vector<std::string> args) {
  CLI::App app;
  app.require_subcommand(1);
  AddSimRenderCommand(app);
  args.insert(args.begin(), {"sim", "render"});
  return rover::testing::RunLabCommand(app, std::move(args));
}

std::string World() { return DefaultDeployDir() + "/worlds/roaming_yard.textproto"; }

std::string TempDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "sim_render_" + name;
  std::filesystem::remove_all(dir);
  return dir;
}

TEST(SimRenderCommandTest, WritesTheImagesAndTheirTruth) {
  const std::string out = TempDir("ok");
  ASSERT_EQ(RunSimRender({"--world", World(), "--pose", "3,3,20", "--out", out}), 0);
  for (const char* name : {"left.png", "right.png", "left_depth.png", "left_depth_color.png", "left_ids.png",
                           "left_points.yml", "calibration.yml", "sky.png"}) {
    EXPECT_TRUE(std::filesystem::exists(out + "/" + name)) << name;
  }
  const cv::Mat depth = cv::imread(out + "/left_depth.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_16UC1);
  EXPECT_EQ(depth.size(), cv::Size(256, 243));
  EXPECT_EQ(depth.at<std::uint16_t>(0, 128), 0);      // sky at the top centre
  EXPECT_GT(depth.at<std::uint16_t>(242, 128), 100);  // ground just ahead at the bottom: > 0.1 m
  EXPECT_LT(depth.at<std::uint16_t>(242, 128), 600);  // and < 0.6 m
  EXPECT_EQ(cv::imread(out + "/sky.png", cv::IMREAD_UNCHANGED).size(), cv::Size(640, 480));
}

TEST(SimRenderCommandTest, FullResolutionOnRequest) {
  const std::string out = TempDir("full");
  ASSERT_EQ(RunSimRender({"--world", World(), "--out", out, "--full-res"}), 0);
  EXPECT_EQ(cv::imread(out + "/left.png", cv::IMREAD_UNCHANGED).size(), cv::Size(512, 486));
}

TEST(SimRenderCommandTest, BadInputExitsWithTwo) {
  const std::string out = TempDir("bad");
  EXPECT_EQ(RunSimRender({"--world", "/no/such/world.textproto", "--out", out}), 2);
  for (const char* pose : {"1,2", "1,x,3", "1,2,3,", "1,2,nan", ""}) {
    EXPECT_EQ(RunSimRender({"--world", World(), "--pose", pose, "--out", out}), 2) << "'" << pose << "'";
  }
  // The output path names a file, not a directory.
  const std::string file = TempDir("file");
  std::ofstream(file) << "x";
  EXPECT_EQ(RunSimRender({"--world", World(), "--out", file}), 2);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace rover
