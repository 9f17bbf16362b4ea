// deploy/config/sim_arm.textproto lists every SimArmOptions field at its compiled-in default with
// the reason for it; the two must agree, or the rover and the tools that skip the file would run
// different arms.
#include <string>

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include "common/options/options_loader.h"
#include "proto/options.pb.h"
#include "rover_server/sim/sim_arm_options.h"

namespace rover {
namespace {

TEST(SimArmDefaultsTest, TheShippedFileEqualsTheCompiledInDefaults) {
  proto::RoverConfig config;
  const Status loaded = MergeTextProtoFile(std::string(ROVER_SOURCE_DIR) + "/deploy/config/sim_arm.textproto", &config);
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  ASSERT_TRUE(config.has_sim_arm());
  std::string differences;
  google::protobuf::util::MessageDifferencer differ;
  differ.ReportDifferencesToString(&differences);
  EXPECT_TRUE(differ.Compare(DefaultSimArmOptions(), config.sim_arm())) << differences;
  EXPECT_TRUE(differ.Compare(DefaultSimArmOptions(), ResolveSimArmOptions(config.sim_arm()))) << differences;
  EXPECT_TRUE(ValidateSimArmOptions(ResolveSimArmOptions(config.sim_arm())).ok());
}

}  // namespace
}  // namespace rover
