// deploy/config/planning.textproto holds every PlanningOptions field at its compiled-in default;
// the two must agree, or the rover and the tools that skip the file would plan differently.
#include <string>

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include "common/options/options_loader.h"
#include "proto/options.pb.h"
#include "rover_server/planning/planning_options.h"

namespace rover {
namespace {

TEST(PlanningDefaultsTest, TheShippedFileEqualsTheCompiledInDefaults) {
  proto::RoverConfig config;
  const Status loaded = MergeTextProtoFile(std::string(ROVER_SOURCE_DIR) + "/deploy/config/planning.textproto", &config);
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  ASSERT_TRUE(config.has_planning());
  std::string differences;
  google::protobuf::util::MessageDifferencer differ;
  differ.ReportDifferencesToString(&differences);
  EXPECT_TRUE(differ.Compare(DefaultPlanningOptions(), config.planning())) << differences;
  // Merged over the defaults (as rover_server loads it) it changes nothing either.
  proto::PlanningOptions merged = DefaultPlanningOptions();
  merged.MergeFrom(config.planning());
  EXPECT_TRUE(differ.Compare(DefaultPlanningOptions(), merged)) << differences;
  EXPECT_TRUE(ValidatePlanningOptions(config.planning()).ok());
}

TEST(PlanningOptionsTest, DefaultsAndThesisAreValidAndRoverRadiusIsHalfTheDiagonal) {
  EXPECT_TRUE(ValidatePlanningOptions(DefaultPlanningOptions()).ok());
  EXPECT_TRUE(ValidatePlanningOptions(ThesisPlanningOptions()).ok());
  EXPECT_NEAR(RoverRadiusM(DefaultPlanningOptions().rover()), 0.3904, 1e-3);
  const auto headings = CandidateHeadingsDeg(DefaultPlanningOptions().reactive());
  EXPECT_EQ(headings.size(), 19u);
  EXPECT_EQ(headings.front(), 0.0);
}

TEST(PlanningOptionsTest, BadValuesAreRejectedWithTheFieldName) {
  proto::PlanningOptions o = DefaultPlanningOptions();
  o.mutable_flow()->set_step_m(-1);
  Status s = ValidatePlanningOptions(o);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("flow.step_m"), std::string::npos) << s.message();
  o = DefaultPlanningOptions();
  o.mutable_reactive()->set_lookahead_m(std::numeric_limits<double>::quiet_NaN());
  s = ValidatePlanningOptions(o);
  EXPECT_NE(s.message().find("reactive.lookahead_m"), std::string::npos) << s.message();
  o = DefaultPlanningOptions();
  o.mutable_rover()->set_frontal_width_m(0);
  EXPECT_NE(ValidatePlanningOptions(o).message().find("rover.frontal_width_m"), std::string::npos);
  o = DefaultPlanningOptions();
  o.mutable_map_obstacles()->set_ground_window_m(0.01);
  EXPECT_NE(ValidatePlanningOptions(o).message().find("map_obstacles.ground_window_m"), std::string::npos);
}

}  // namespace
}  // namespace rover
