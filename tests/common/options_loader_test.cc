#include "common/options/options_loader.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "proto/options.pb.h"

namespace rover {
namespace {

class OptionsLoaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("options_loader_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const auto path = dir_ / name;
    std::ofstream(path) << text;
    return path.string();
  }
  std::filesystem::path dir_;
};

TEST_F(OptionsLoaderTest, LaterFilesOverrideEarlierOnesFieldByField) {
  Write("a.textproto", "server { server_name: 'a' heartbeat_period_s: 1.0 }");
  Write("b.textproto", "server { heartbeat_period_s: 0.5 }");
  Write("ignored.txt", "this is not loaded");
  const std::string extra = Write("extra.cfg", "drive { increment_m: 0.1 }");
  proto::RoverConfig config;
  ASSERT_TRUE(LoadLayeredOptions(dir_.string(), {extra}, &config).ok());
  EXPECT_EQ(config.server().server_name(), "a");
  EXPECT_DOUBLE_EQ(config.server().heartbeat_period_s(), 0.5);
  EXPECT_DOUBLE_EQ(config.drive().increment_m(), 0.1);
}

TEST_F(OptionsLoaderTest, ALaterFileCanSetAFieldBackToZero) {
  Write("a.textproto", "sim { real_time_factor: 10 } server { stop_on_commander_link_loss: true }");
  const std::string extra = Write("zero.cfg", "sim { real_time_factor: 0 } server { stop_on_commander_link_loss: false }");
  proto::RoverConfig config;
  ASSERT_TRUE(LoadLayeredOptions(dir_.string(), {extra}, &config).ok());
  EXPECT_EQ(config.sim().real_time_factor(), 0.0);
  EXPECT_FALSE(config.server().stop_on_commander_link_loss());
}

TEST_F(OptionsLoaderTest, ALaterListReplacesTheEarlierList) {
  Write("a.textproto", "perception { terrain_map { search_area_fractions: [0, 0, 1, 1] initial_step_px: 16 } }");
  const std::string extra = Write("area.cfg", "perception { terrain_map { search_area_fractions: [0.1, 0.4, 0.9, 1] } }");
  proto::RoverConfig config;
  ASSERT_TRUE(LoadLayeredOptions(dir_.string(), {extra}, &config).ok());
  const auto& area = config.perception().terrain_map().search_area_fractions();
  ASSERT_EQ(area.size(), 4);
  EXPECT_DOUBLE_EQ(area[1], 0.4);
  EXPECT_EQ(config.perception().terrain_map().initial_step_px(), 16u);  // untouched fields stay
}

TEST_F(OptionsLoaderTest, ErrorNamesTheFileLineAndColumn) {
  const std::string path = Write("bad.textproto", "server {\n  no_such_field: 3\n}\n");
  proto::RoverConfig config;
  const Status status = MergeTextProtoFile(path, &config);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find(path + ":2:"), std::string::npos) << status.message();
  EXPECT_NE(status.message().find("no_such_field"), std::string::npos) << status.message();
}

TEST_F(OptionsLoaderTest, AFailedFileLeavesTheMessageUntouched) {
  const std::string path = Write("half.textproto", "server { server_name: 'x' }\ngarbage here\n");
  proto::RoverConfig config;
  config.mutable_server()->set_server_name("before");
  EXPECT_FALSE(MergeTextProtoFile(path, &config).ok());
  EXPECT_EQ(config.server().server_name(), "before");
}

TEST_F(OptionsLoaderTest, MissingFileAndMissingDirectoryAreErrors) {
  proto::RoverConfig config;
  EXPECT_NE(MergeTextProtoFile((dir_ / "nope.textproto").string(), &config).message().find("cannot open"),
            std::string::npos);
  EXPECT_FALSE(LoadLayeredOptions((dir_ / "no_dir").string(), {}, &config).ok());
}

TEST(DeployConfigTest, ShippedDefaultsLoad) {
  proto::RoverConfig config;
  ASSERT_TRUE(LoadLayeredOptions(DefaultDeployDir() + "/config", {}, &config).ok());
  EXPECT_GT(config.server().heartbeat_period_s(), 0.0);
  EXPECT_DOUBLE_EQ(config.drive().increment_m(), 0.20);  // thesis 2.1.1
}

}  // namespace
}  // namespace rover
