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

TEST(CliStepsTest, ArmRoutinesTakeASampleIdOrARoverFramePoint) {
  auto by_id = ParseCliStep({"acquire", "7"});
  ASSERT_TRUE(by_id.ok()) << by_id.status().message();
  EXPECT_EQ(by_id->command.acquire_sample().target().sample_id(), 7u);
  auto by_point = ParseCliStep({"image", "0.62,-0.05,0.02"});
  ASSERT_TRUE(by_point.ok()) << by_point.status().message();
  EXPECT_DOUBLE_EQ(by_point->command.image_sample().target().point_rover_m().x_m(), 0.62);
  EXPECT_DOUBLE_EQ(by_point->command.image_sample().target().point_rover_m().y_m(), -0.05);
  EXPECT_TRUE(ParseCliStep({"abrade", "3"})->command.has_abrade_sample());
  EXPECT_TRUE(ParseCliStep({"deploy", "0.8,0,0.02"})->command.has_deploy_instrument());
  EXPECT_TRUE(ParseCliStep({"home-arm"})->command.has_home_arm());
  for (const char* bad : {"0", "-2", "x", "1,2", "1,2,3,4", "0.6,nan,0", "3.5"}) {
    EXPECT_FALSE(ParseCliStep({"acquire", bad}).ok()) << bad;
  }
  EXPECT_FALSE(ParseCliStep({"image"}).ok());
}

TEST(CliStepsTest, TrenchAndDesignate) {
  auto trench = ParseCliStep({"trench", "0.7,0.05", "0.15", "0.03"});
  ASSERT_TRUE(trench.ok()) << trench.status().message();
  const auto& t = trench->command.dig_trench();
  EXPECT_DOUBLE_EQ(t.x_m(), 0.7);
  EXPECT_DOUBLE_EQ(t.y_m(), 0.05);
  EXPECT_DOUBLE_EQ(t.length_m(), 0.15);
  EXPECT_DOUBLE_EQ(t.depth_m(), 0.03);
  EXPECT_FALSE(ParseCliStep({"trench", "0.7,0.05,0", "0.15", "0.03"}).ok());
  EXPECT_FALSE(ParseCliStep({"trench", "0.7,0.05", "0.15"}).ok());
  auto designate = ParseCliStep({"designate", "0.6,0,0.02", "0.04"});
  ASSERT_TRUE(designate.ok());
  EXPECT_DOUBLE_EQ(designate->command.designate_sample().size_m(), 0.04);
}

TEST(CliStepsTest, GotoTakesAGoalAndOptionalToleranceAndPlanner) {
  auto step = ParseCliStep({"goto", "3.5", "4", "--tolerance", "0.2", "--planner", "thesis", "--max-steps", "50"});
  ASSERT_TRUE(step.ok()) << step.status().message();
  const proto::GoTo& g = step->command.goto_();
  EXPECT_DOUBLE_EQ(g.x_m(), 3.5);
  EXPECT_DOUBLE_EQ(g.y_m(), 4.0);
  EXPECT_DOUBLE_EQ(g.tolerance_m(), 0.2);
  EXPECT_EQ(g.planner(), proto::PLANNER_THESIS);
  EXPECT_EQ(g.max_steps(), 50u);
  auto plain = ParseCliStep({"goto", "1", "2"});
  ASSERT_TRUE(plain.ok());
  EXPECT_DOUBLE_EQ(plain->command.goto_().tolerance_m(), 0.0);  // the server's default
  EXPECT_EQ(plain->command.goto_().planner(), proto::PLANNER_DEFAULT);
  for (const std::vector<std::string>& bad :
       std::vector<std::vector<std::string>>{{"goto"}, {"goto", "1"}, {"goto", "1", "nan"}, {"goto", "x", "2"},
                                             {"goto", "1", "2", "--tolerance"}, {"goto", "1", "2", "--tolerance", "-1"},
                                             {"goto", "1", "2", "--tolerance", "0"}, {"goto", "1", "2", "--speed", "3"},
                                             {"goto", "1", "2", "--planner", "astar"},
                                             {"goto", "1", "2", "--max-steps", "2.5"},
                                             {"goto", "1", "2", "--max-steps", "0"}}) {
    EXPECT_FALSE(ParseCliStep(bad).ok()) << bad.size();
  }
}

TEST(CliStepsTest, RoamTakesAWholeNumberOfSteps) {
  auto step = ParseCliStep({"roam", "--steps", "200"});
  ASSERT_TRUE(step.ok()) << step.status().message();
  EXPECT_EQ(step->command.roam().steps(), 200u);
  for (const char* bad : {"0", "-3", "2.5", "2001", "many"}) {
    EXPECT_FALSE(ParseCliStep({"roam", "--steps", bad}).ok()) << bad;
  }
  EXPECT_FALSE(ParseCliStep({"roam"}).ok());
  EXPECT_FALSE(ParseCliStep({"roam", "200"}).ok());
}

TEST(CliStepsTest, ObstacleAddClearList) {
  auto add = ParseCliStep({"obstacle", "add", "2", "3.5", "0.25"});
  ASSERT_TRUE(add.ok()) << add.status().message();
  EXPECT_DOUBLE_EQ(add->command.obstacle().add().x_m(), 2.0);
  EXPECT_DOUBLE_EQ(add->command.obstacle().add().y_m(), 3.5);
  EXPECT_DOUBLE_EQ(add->command.obstacle().add().radius_m(), 0.25);
  EXPECT_TRUE(ParseCliStep({"obstacle", "clear"})->command.obstacle().has_clear());
  EXPECT_TRUE(ParseCliStep({"obstacle", "list"})->command.obstacle().has_list());
  for (const std::vector<std::string>& bad :
       std::vector<std::vector<std::string>>{{"obstacle"}, {"obstacle", "add", "1", "2"}, {"obstacle", "add", "1", "2", "0"},
                                             {"obstacle", "add", "1", "2", "-1"}, {"obstacle", "add", "1", "inf", "1"},
                                             {"obstacle", "remove"}, {"obstacle", "clear", "all"}}) {
    EXPECT_FALSE(ParseCliStep(bad).ok()) << bad.size();
  }
  EXPECT_NE(CliStepHelp().find("goto X Y [--tolerance M]"), std::string::npos);
  EXPECT_NE(CliStepHelp().find("roam --steps N"), std::string::npos);
  EXPECT_NE(CliStepHelp().find("obstacle add X Y RADIUS"), std::string::npos);
}

TEST(CliStepsTest, SimFaultNamesTheFaultAndClearsWithTheFlag) {
  auto inject = ParseCliStep({"sim", "fault", "stuck-wheel"});
  ASSERT_TRUE(inject.ok()) << inject.status().message();
  EXPECT_EQ(inject->command.sim_fault().kind(), proto::FAULT_STUCK_WHEEL);
  EXPECT_FALSE(inject->command.sim_fault().clear());
  auto clear = ParseCliStep({"sim", "fault", "soft-soil", "--clear"});
  ASSERT_TRUE(clear.ok()) << clear.status().message();
  EXPECT_EQ(clear->command.sim_fault().kind(), proto::FAULT_SOFT_SOIL);
  EXPECT_TRUE(clear->command.sim_fault().clear());
  for (const char* name : {"camera-dropout", "camera-noise", "arm-encoder"}) {
    auto step = ParseCliStep({"sim", "fault", name});
    ASSERT_TRUE(step.ok()) << name;
    EXPECT_EQ(CliFaultName(step->command.sim_fault().kind()), name);
  }
  EXPECT_NE(ParseCliStep({"sim", "fault", "gremlins"}).status().message().find("unknown fault 'gremlins'"),
            std::string::npos);
  EXPECT_FALSE(ParseCliStep({"sim", "fault"}).ok());
  EXPECT_FALSE(ParseCliStep({"sim", "break", "stuck-wheel"}).ok());
  EXPECT_FALSE(ParseCliStep({"sim", "fault", "stuck-wheel", "--now"}).ok());
}

}  // namespace
}  // namespace rover
