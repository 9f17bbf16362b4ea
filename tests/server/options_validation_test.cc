#include <cmath>

#include <gtest/gtest.h>

#include "rover_server/behaviors/drive_options.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/server/server_options.h"
#include "rover_server/sim/sim_options.h"
#include "tests/support/loopback_server.h"

namespace rover {
namespace {

TEST(OptionsValidationTest, ShippedDefaultsAreValid) {
  const proto::RoverConfig config = testing::TestConfig();
  EXPECT_TRUE(ValidateServerOptions(config.server()).ok());
  EXPECT_TRUE(ValidateDriveOptions(config.drive()).ok());
  EXPECT_TRUE(ValidateSimOptions(config.sim()).ok());
  // The camera stream goes out one session at a time unless a config says otherwise.
  EXPECT_EQ(config.server().bulk_write_slots(), 1u);
}

TEST(OptionsValidationTest, NonsenseIsRejectedNamingTheField) {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_server()->set_heartbeats_until_lost(1);
  EXPECT_NE(ValidateServerOptions(config.server()).message().find("heartbeats_until_lost"), std::string::npos);
  config = testing::TestConfig();
  config.mutable_server()->set_max_frame_bytes(1u << 30);
  EXPECT_NE(ValidateServerOptions(config.server()).message().find("max_frame_bytes"), std::string::npos);
  config = testing::TestConfig();
  config.mutable_server()->set_bulk_slot_s(std::nan(""));
  EXPECT_NE(ValidateServerOptions(config.server()).message().find("bulk_slot_s"), std::string::npos);
  config = testing::TestConfig();
  config.mutable_server()->set_bulk_write_slots(5000);
  EXPECT_NE(ValidateServerOptions(config.server()).message().find("bulk_write_slots"), std::string::npos);
  config = testing::TestConfig();
  config.mutable_drive()->set_increment_m(-1);
  EXPECT_NE(ValidateDriveOptions(config.drive()).message().find("increment_m"), std::string::npos);
  config = testing::TestConfig();
  config.mutable_sim()->set_real_time_factor(-1);
  EXPECT_NE(ValidateSimOptions(config.sim()).message().find("real_time_factor"), std::string::npos);
}

// The rover can run a preset's terrain maps: the file is merged over terrain_map at start-up, and
// a missing or malformed one stops the service with the file named.
TEST(OptionsValidationTest, PerceptionTakesATerrainMapPresetFile) {
  const std::string deploy = std::string(ROVER_SOURCE_DIR) + "/deploy";
  proto::PerceptionOptions options = testing::TestConfig().perception();
  options.set_terrain_map_preset_file("presets/stereo_sim.textproto");
  auto service = PerceptionService::Create(options, deploy);
  ASSERT_TRUE(service.ok()) << service.status().message();
  EXPECT_GT((*service)->terrain_map_options().epipolar_refine_iterations(), 0u);
  EXPECT_TRUE((*service)->terrain_map_options().left_right_check());
  options.set_terrain_map_preset_file("presets/no_such_preset.textproto");
  service = PerceptionService::Create(options, deploy);
  ASSERT_FALSE(service.ok());
  EXPECT_NE(service.status().message().find("no_such_preset"), std::string::npos) << service.status().message();
}

}  // namespace
}  // namespace rover
