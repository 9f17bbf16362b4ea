#include "ground_station/cli/cli_steps.h"

#include <gtest/gtest.h>

namespace rover {
namespace {

TEST(CliStepsTest, DriveBackwardIsANegativeDistance) {
  auto step = ParseCliStep({"drive", "backward", "0.4"});
  ASSERT_TRUE(step.ok());
  EXPECT_DOUBLE_EQ(step->command.drive_forward().distance_m(), -0.4);
}

TEST(CliStepsTest, NumbersMustBeWholeFiniteNumbers) {
  EXPECT_FALSE(ParseCliStep({"rotate", "10deg"}).ok());
  EXPECT_FALSE(ParseCliStep({"rotate", "nan"}).ok());
  EXPECT_FALSE(ParseCliStep({"rotate", "1e999"}).ok());
  EXPECT_TRUE(ParseCliStep({"rotate", "-12.5"}).ok());
}

TEST(CliStepsTest, ArityIsChecked) {
  EXPECT_FALSE(ParseCliStep({"stop", "now"}).ok());
  EXPECT_FALSE(ParseCliStep({"drive", "forward"}).ok());
  EXPECT_NE(ParseCliStep({"warp"}).status().message().find("unknown command 'warp'"), std::string::npos);
}

}  // namespace
}  // namespace rover
