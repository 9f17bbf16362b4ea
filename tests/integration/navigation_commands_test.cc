// goto, roam and obstacle through the server and the link: the yard in the Welcome, the
// operator's obstacles kept on the server, every bad input rejected with its reason before the
// rover moves, one routine at a time, and a short goto that arrives with its track in the ack.
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "ground_station/link/rover_link.h"
#include "tests/support/loopback_server.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

using testing::LoopbackServer;

LinkOptions Options(std::uint16_t port) { return testing::TestLinkOptions(port, "navigation-test"); }

proto::Command Goto(double x, double y, double tolerance = 0.0) {
  proto::Command c;
  c.mutable_goto_()->set_x_m(x);
  c.mutable_goto_()->set_y_m(y);
  c.mutable_goto_()->set_tolerance_m(tolerance);
  return c;
}

proto::Command AddObstacle(double x, double y, double r) {
  proto::Command c;
  auto* add = c.mutable_obstacle()->mutable_add();
  add->set_x_m(x);
  add->set_y_m(y);
  add->set_radius_m(r);
  return c;
}

proto::Command Roam(std::uint32_t steps) {
  proto::Command c;
  c.mutable_roam()->set_steps(steps);
  return c;
}

struct Fixture {
  LoopbackServer server;
  RoverLink link;
  Fixture() : link(Options(server.port())) { EXPECT_TRUE(link.Connect().ok()); }
  proto::CommandAck Run(const proto::Command& c, double timeout_s = 10.0) {
    auto ack = link.Execute(c, timeout_s);
    EXPECT_TRUE(ack.ok()) << ack.status().message();
    return ack.ok() ? *ack : proto::CommandAck();
  }
};

TEST(NavigationCommandsTest, TheWelcomeTellsTheYardsSizeAndOutline) {
  Fixture f;
  const proto::YardOutline& yard = f.link.welcome().yard();
  EXPECT_DOUBLE_EQ(yard.size_x_m(), 6.0);
  EXPECT_DOUBLE_EQ(yard.size_y_m(), 6.0);
  EXPECT_EQ(yard.outline_size(), 4);
}

TEST(NavigationCommandsTest, ObstaclesAreKeptOnTheServerListedAndCleared) {
  Fixture f;
  proto::CommandAck ack = f.Run(AddObstacle(2.0, 3.0, 0.3));
  ASSERT_EQ(ack.state(), proto::ACK_COMPLETED) << ack.message();
  ack = f.Run(AddObstacle(2.3, 3.1, 0.3));  // overlapping the first: accepted, the planner merges them
  ASSERT_EQ(ack.state(), proto::ACK_COMPLETED) << ack.message();
  proto::Command list;
  list.mutable_obstacle()->mutable_list();
  ack = f.Run(list);
  ASSERT_EQ(ack.navigation_result().obstacles_size(), 2);
  EXPECT_NEAR(ack.navigation_result().obstacles(1).center().x_m(), 2.3, 1e-9);
  // Another client sees the same obstacles, in telemetry.
  RoverLink observer([&] {
    LinkOptions o = Options(f.server.port());
    o.request_authority = false;
    return o;
  }());
  ASSERT_TRUE(observer.Connect().ok());
  ASSERT_TRUE(testing::WaitFor([&] {
    auto t = observer.latest_telemetry();
    return t && t->navigation().obstacles_size() == 2;
  }, 5.0));
  proto::Command clear;
  clear.mutable_obstacle()->mutable_clear();
  ack = f.Run(clear);
  EXPECT_EQ(ack.state(), proto::ACK_COMPLETED);
  EXPECT_EQ(ack.navigation_result().obstacles_size(), 0);
}

TEST(NavigationCommandsTest, BadObstaclesAreRejectedWithTheirReason) {
  Fixture f;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const proto::Command& c : {AddObstacle(2, 3, -0.1), AddObstacle(2, 3, 0), AddObstacle(2, 3, 5.0),
                                  AddObstacle(nan, 3, 0.2), AddObstacle(2, 3, nan), AddObstacle(-1, 3, 0.2),
                                  AddObstacle(2, 7, 0.2)}) {
    const proto::CommandAck ack = f.Run(c);
    EXPECT_EQ(ack.state(), proto::ACK_REJECTED) << c.ShortDebugString();
    EXPECT_EQ(ack.reason(), proto::REASON_OUT_OF_RANGE) << c.ShortDebugString();
  }
  proto::Command empty;
  empty.mutable_obstacle();
  EXPECT_EQ(f.Run(empty).state(), proto::ACK_REJECTED);
}

TEST(NavigationCommandsTest, BadGoalsAreRejectedBeforeTheRoverMoves) {
  Fixture f;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    proto::Command command;
    proto::Reason reason;
  };
  ASSERT_EQ(f.Run(AddObstacle(3.0, 3.0, 0.4)).state(), proto::ACK_COMPLETED);
  ASSERT_EQ(f.Run(AddObstacle(3.5, 3.0, 0.4)).state(), proto::ACK_COMPLETED);  // overlapping
  const Case cases[] = {
      {Goto(7.0, 3.0), proto::REASON_GOAL_OUTSIDE_YARD},
      {Goto(3.0, -0.5), proto::REASON_GOAL_OUTSIDE_YARD},
      {Goto(0.05, 3.0), proto::REASON_GOAL_OUTSIDE_YARD},  // the rover's centre cannot get that near the edge
      {Goto(3.0, 3.1), proto::REASON_GOAL_IN_OBSTACLE},
      {Goto(3.25, 3.0), proto::REASON_GOAL_IN_OBSTACLE},   // where the two overlap
      {Goto(3.0, 3.6), proto::REASON_GOAL_IN_OBSTACLE},    // outside the outline, inside the rover's reach of it
      {Goto(nan, 3.0), proto::REASON_OUT_OF_RANGE},
      {Goto(2.0, 3.0, -1.0), proto::REASON_OUT_OF_RANGE},
      {Goto(2.0, 3.0, 10.0), proto::REASON_OUT_OF_RANGE},
      {Roam(0), proto::REASON_OUT_OF_RANGE},
      {Roam(100000), proto::REASON_OUT_OF_RANGE},
  };
  for (const Case& c : cases) {
    const proto::CommandAck ack = f.Run(c.command);
    EXPECT_EQ(ack.state(), proto::ACK_REJECTED) << c.command.ShortDebugString() << ": " << ack.message();
    EXPECT_EQ(ack.reason(), c.reason) << c.command.ShortDebugString() << ": " << ack.message();
    EXPECT_FALSE(ack.message().empty());
  }
  EXPECT_DOUBLE_EQ(f.server.state().Snapshot().odometer_m, 0.0);
}

TEST(NavigationCommandsTest, ASecondRoutineWhileOneRunsIsRejectedAndStopCancelsTheFirst) {
  Fixture f;
  auto first = f.link.Send(Goto(5.0, 3.0));
  ASSERT_TRUE(first.ok());
  ASSERT_TRUE(testing::WaitFor([&] {
    auto t = f.link.latest_telemetry();
    return t && t->active_command() == "goto";
  }, 10.0));
  const proto::CommandAck second = f.Run(Goto(4.0, 3.0));
  EXPECT_EQ(second.state(), proto::ACK_REJECTED);
  EXPECT_EQ(second.reason(), proto::REASON_ROUTINE_RUNNING) << second.message();
  EXPECT_EQ(f.Run(Roam(5)).reason(), proto::REASON_ROUTINE_RUNNING);
  proto::Command stop;
  stop.mutable_stop();
  EXPECT_EQ(f.Run(stop).state(), proto::ACK_COMPLETED);
  auto final_ack = f.link.AwaitFinal(*first, 20.0);
  ASSERT_TRUE(final_ack.has_value());
  EXPECT_EQ(final_ack->state(), proto::ACK_CANCELLED) << final_ack->message();
  EXPECT_TRUE(final_ack->has_navigation_result());
}

TEST(NavigationCommandsTest, AShortGotoArrivesWithinToleranceAndReturnsItsTrack) {
  Fixture f;
  // The rover at (0.5, 3.0) facing east on the flat yard with the ideal drive: 1 m ahead, then a little left.
  const proto::CommandAck ack = f.Run(Goto(1.5, 3.3, 0.15), 120.0);
  ASSERT_EQ(ack.state(), proto::ACK_COMPLETED) << proto::Reason_Name(ack.reason()) << ": " << ack.message();
  const proto::NavigationResult& r = ack.navigation_result();
  EXPECT_EQ(r.routine(), "goto");
  EXPECT_LE(r.final_error_m(), 0.15);
  EXPECT_GE(r.forwards(), 4u);  // at least 0.8 m in 0.2 m steps
  EXPECT_EQ(r.track_size(), static_cast<int>(r.steps()) + 1);
  const std::optional<Pose2> truth = f.server.sim().hardware().ground_truth->TruePose();
  ASSERT_TRUE(truth.has_value());
  EXPECT_LT(std::hypot(truth->x_m - 1.5, truth->y_m - 3.3), 0.2);
}

}  // namespace
}  // namespace rover
