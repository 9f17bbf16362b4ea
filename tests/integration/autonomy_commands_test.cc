// The executive through the server and the link: autonomy_start runs fig. 3.31's cycle with its
// status in telemetry (16) and in autonomy_status's ack, autonomy_stop ends it with the cause,
// every bad request is rejected with its reason before the rover moves, one run at a time, an
// observer may ask but not command, and the commander's link loss follows the autonomous policy.
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/framing/frame_codec.h"
#include "ground_station/link/rover_link.h"
#include "tests/support/loopback_server.h"
#include "tests/support/raw_client.h"
#include "tests/support/wait_for.h"

namespace rover {
namespace {

using testing::LoopbackServer;
using testing::RawClient;
using testing::WaitFor;

// The thesis 4.6 sample field, the arm homed at start-up.
proto::RoverConfig SampleFieldConfig(bool plain = false) {
  proto::RoverConfig config = plain ? testing::TestPlainConfig() : testing::TestConfig();
  config.mutable_sim()->set_world_file(std::string(ROVER_SOURCE_DIR) + "/deploy/worlds/sample_field.textproto");
  return config;
}

proto::Command Start(std::uint32_t steps) {
  proto::Command c;
  c.mutable_autonomy_start()->set_max_steps(steps);
  return c;
}

// A link to a plain-TCP server (the RawClient commander's), as an observer.
LinkOptions PlainObserver(std::uint16_t port) {
  LinkOptions o;
  o.port = port;
  o.client_name = "observer";
  o.request_authority = false;
  o.connect_timeout_s = 3.0;
  return o;
}

proto::Command StatusRequest() {
  proto::Command c;
  c.mutable_autonomy_status();
  return c;
}

struct Watcher {
  std::mutex mutex;
  std::vector<proto::Event> events;
  std::vector<proto::CommandAck> finals;  // autonomy_start's final acks
  void Attach(RoverLink& link) {
    link.OnEvent([this](const proto::Event& e) {
      std::lock_guard<std::mutex> lock(mutex);
      events.push_back(e);
    });
    link.OnAck([this](const proto::CommandAck& a) {
      std::lock_guard<std::mutex> lock(mutex);
      const bool ended = a.state() == proto::ACK_COMPLETED || a.state() == proto::ACK_FAILED ||
                         a.state() == proto::ACK_CANCELLED;  // not a refusal of another start
      if (a.command_name() == "autonomy_start" && ended) finals.push_back(a);
    });
  }
  bool HasEvent(const std::string& part) {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& e : events) {
      if (e.text().find(part) != std::string::npos) return true;
    }
    return false;
  }
  std::size_t Finals() {
    std::lock_guard<std::mutex> lock(mutex);
    return finals.size();
  }
};

bool RunningPast(const RoverLink& link, std::uint32_t step) {
  auto t = link.latest_telemetry();
  return t && t->autonomy().running() && t->autonomy().step() >= step;
}

TEST(AutonomyCommandsTest, StartRunsTheCycleWithStatusInTelemetryAndStopEndsIt) {
  LoopbackServer server(SampleFieldConfig());
  RoverLink link(testing::TestLinkOptions(server.port(), "autonomy"));
  Watcher watcher;
  watcher.Attach(link);
  ASSERT_TRUE(link.Connect().ok());
  auto sent = link.Send(Start(2000));
  ASSERT_TRUE(sent.ok()) << sent.status().message();
  ASSERT_TRUE(WaitFor([&] { return RunningPast(link, 2); }, 120.0)) << "the run did not reach step 2";
  const proto::Telemetry t = *link.latest_telemetry();
  EXPECT_EQ(t.active_command(), "autonomy_start");
  EXPECT_EQ(t.autonomy().request().module(), proto::SAMPLE_MODULE_ACQUIRE);  // the configured default
  EXPECT_EQ(t.autonomy().request().max_steps(), 2000u);
  EXPECT_GT(t.autonomy().request().interest_threshold(), 0.0);  // resolved from the segmentation options
  EXPECT_GE(t.autonomy().recent_steps_size(), 2);

  auto status = link.Execute(StatusRequest(), 10.0);
  ASSERT_TRUE(status.ok());
  EXPECT_EQ(status->state(), proto::ACK_COMPLETED);
  EXPECT_TRUE(status->autonomy_status().running());

  // Another run, or a goto, while this one runs: refused.
  auto again = link.Execute(Start(5), 10.0);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->state(), proto::ACK_REJECTED);
  EXPECT_EQ(again->reason(), proto::REASON_ROUTINE_RUNNING) << again->message();
  proto::Command acquire;
  acquire.mutable_acquire_sample()->mutable_target()->set_sample_id(1);
  auto arm = link.Execute(acquire, 10.0);
  ASSERT_TRUE(arm.ok());
  EXPECT_EQ(arm->state(), proto::ACK_REJECTED);

  proto::Command stop;
  stop.mutable_autonomy_stop();
  auto stopped = link.Execute(stop, 10.0);
  ASSERT_TRUE(stopped.ok());
  EXPECT_EQ(stopped->state(), proto::ACK_COMPLETED) << stopped->message();
  ASSERT_TRUE(WaitFor([&] { return watcher.Finals() == 1; }, 60.0));
  const proto::CommandAck final_ack = watcher.finals[0];
  EXPECT_EQ(final_ack.state(), proto::ACK_CANCELLED) << final_ack.message();
  EXPECT_EQ(final_ack.autonomy_status().end_cause(), proto::AUTONOMY_END_OPERATOR_STOP);
  EXPECT_FALSE(final_ack.autonomy_status().running());
  EXPECT_EQ(final_ack.autonomy_status().collisions(), 0u);
  EXPECT_TRUE(WaitFor([&] {
    auto latest = link.latest_telemetry();
    return latest && !latest->autonomy().running() &&
           latest->autonomy().end_cause() == proto::AUTONOMY_END_OPERATOR_STOP;
  }, 5.0));
  // Nothing running now: autonomy_stop says so and completes.
  stopped = link.Execute(stop, 10.0);
  ASSERT_TRUE(stopped.ok());
  EXPECT_NE(stopped->message().find("no autonomous run"), std::string::npos) << stopped->message();
}

TEST(AutonomyCommandsTest, BadRequestsAreRejectedWithTheirReasonBeforeAnythingMoves) {
  LoopbackServer server(SampleFieldConfig());
  RoverLink link(testing::TestLinkOptions(server.port(), "autonomy"));
  ASSERT_TRUE(link.Connect().ok());
  const Pose2 start = *server.sim().hardware().ground_truth->TruePose();
  auto expect = [&](proto::Command c, proto::Reason reason, const std::string& says) {
    auto ack = link.Execute(c, 10.0);
    ASSERT_TRUE(ack.ok()) << ack.status().message();
    EXPECT_EQ(ack->state(), proto::ACK_REJECTED) << says;
    EXPECT_EQ(ack->reason(), reason) << ack->message();
    EXPECT_NE(ack->message().find(says), std::string::npos) << ack->message();
  };
  expect(Start(2001), proto::REASON_OUT_OF_RANGE, "max_steps 2001");
  proto::Command c = Start(5);
  c.mutable_autonomy_start()->set_interest_threshold(std::numeric_limits<double>::quiet_NaN());
  expect(c, proto::REASON_OUT_OF_RANGE, "interest threshold");
  c = Start(5);
  c.mutable_autonomy_start()->set_beta(-1.0);
  expect(c, proto::REASON_OUT_OF_RANGE, "beta");
  c = Start(5);
  c.mutable_autonomy_start()->set_max_duration_s(std::numeric_limits<double>::infinity());
  expect(c, proto::REASON_OUT_OF_RANGE, "max_duration_s");
  c = Start(5);
  c.mutable_autonomy_start()->mutable_goal()->set_x_m(9.0);
  c.mutable_autonomy_start()->mutable_goal()->set_y_m(1.0);
  expect(c, proto::REASON_GOAL_OUTSIDE_YARD, "outside the yard");
  c = Start(5);
  c.mutable_autonomy_start()->set_goal_tolerance_m(0.5);
  expect(c, proto::REASON_OUT_OF_RANGE, "without a goal");
  c = Start(5);
  c.mutable_autonomy_start()->set_module(static_cast<proto::SampleModule>(77));
  expect(c, proto::REASON_OUT_OF_RANGE, "unknown sample module");

  // An observer may ask for the status, never start or stop a run.
  RoverLink observer(testing::TestLinkOptions(server.port(), "observer", false, /*observer_certificate=*/true));
  ASSERT_TRUE(observer.Connect().ok());
  auto refused = observer.Execute(Start(5), 10.0);
  ASSERT_TRUE(refused.ok());
  EXPECT_EQ(refused->state(), proto::ACK_REJECTED);
  EXPECT_EQ(refused->reason(), proto::REASON_ROLE_FORBIDS);
  auto status = observer.Execute(StatusRequest(), 10.0);
  ASSERT_TRUE(status.ok());
  EXPECT_EQ(status->state(), proto::ACK_COMPLETED);
  EXPECT_FALSE(status->autonomy_status().running());
  const Pose2 now = *server.sim().hardware().ground_truth->TruePose();
  EXPECT_EQ(now.x_m, start.x_m);
  EXPECT_EQ(now.y_m, start.y_m);
}

proto::Envelope CommandEnvelope(const proto::Command& command) {
  proto::Envelope e = NewEnvelope();
  *e.mutable_command() = command;
  return e;
}

// The commander (a hand-written client, so it can fall silent) starts a run and goes quiet.
void StartAndFallSilent(RawClient& commander) {
  commander.SendHello(true);
  ASSERT_TRUE(commander.ReadUntil([](const proto::Envelope& e) { return e.has_welcome(); }, 3.0));
  proto::Command start = Start(2000);
  start.set_sequence(1);
  commander.SendEnvelope(CommandEnvelope(start));
  ASSERT_TRUE(commander.ReadUntil(
      [](const proto::Envelope& e) { return e.has_ack() && e.ack().state() == proto::ACK_EXECUTING; }, 30.0));
}

TEST(AutonomyCommandsTest, OnTheCommandersLinkLossTheRunCarriesOnByDefaultAndAnEventSaysSo) {
  proto::RoverConfig config = SampleFieldConfig(/*plain=*/true);
  ASSERT_EQ(config.server().autonomous_link_loss_policy(), proto::LINK_LOSS_CARRY_ON) << "deploy/config's policy";
  LoopbackServer server(config);
  RoverLink observer(PlainObserver(server.port()));
  Watcher watcher;
  watcher.Attach(observer);
  ASSERT_TRUE(observer.Connect().ok());
  {
    RawClient commander(server.port());
    StartAndFallSilent(commander);
    ASSERT_TRUE(WaitFor([&] { return watcher.HasEvent("carrying on with autonomy_start"); }, 10.0));
  }
  // Still running some steps later: the link loss did not stop it.
  const std::uint32_t step = observer.latest_telemetry()->autonomy().step();
  EXPECT_TRUE(WaitFor([&] { return RunningPast(observer, step + 2); }, 120.0));
  EXPECT_EQ(watcher.Finals(), 0u);
}

TEST(AutonomyCommandsTest, WithTheStopPolicyTheRunStopsOnTheCommandersLinkLoss) {
  proto::RoverConfig config = SampleFieldConfig(/*plain=*/true);
  config.mutable_server()->set_autonomous_link_loss_policy(proto::LINK_LOSS_STOP);
  LoopbackServer server(config);
  RoverLink observer(PlainObserver(server.port()));
  Watcher watcher;
  watcher.Attach(observer);
  ASSERT_TRUE(observer.Connect().ok());
  RawClient commander(server.port());
  StartAndFallSilent(commander);
  ASSERT_TRUE(WaitFor([&] { return watcher.Finals() == 1; }, 30.0));
  EXPECT_EQ(watcher.finals[0].state(), proto::ACK_CANCELLED);
  EXPECT_EQ(watcher.finals[0].autonomy_status().end_cause(), proto::AUTONOMY_END_LINK_LOST);
  EXPECT_TRUE(watcher.HasEvent("stopped autonomy_start (autonomous: policy stop)"));
}

}  // namespace
}  // namespace rover
