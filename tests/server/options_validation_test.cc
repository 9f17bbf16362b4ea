#include <gtest/gtest.h>

#include "rover_server/behaviors/drive_options.h"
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
}

TEST(OptionsValidationTest, NonsenseIsRejectedNamingTheField) {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_server()->set_heartbeats_until_lost(1);
  EXPECT_NE(ValidateServerOptions(config.server()).message().find("heartbeats_until_lost"), std::string::npos);
  config = testing::TestConfig();
  config.mutable_server()->set_max_frame_bytes(1u << 30);
  EXPECT_NE(ValidateServerOptions(config.server()).message().find("max_frame_bytes"), std::string::npos);
  config = testing::TestConfig();
  config.mutable_drive()->set_increment_m(-1);
  EXPECT_NE(ValidateDriveOptions(config.drive()).message().find("increment_m"), std::string::npos);
  config = testing::TestConfig();
  config.mutable_sim()->set_real_time_factor(-1);
  EXPECT_NE(ValidateSimOptions(config.sim()).message().find("real_time_factor"), std::string::npos);
}

}  // namespace
}  // namespace rover
