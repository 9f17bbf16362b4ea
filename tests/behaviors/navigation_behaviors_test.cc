// goto and roam as behaviors, on fake hardware: the safe stops (an empty terrain map, a missing
// or non-finite estimate, a cancel) never move the rover, and the boundary rejects bad goals with
// their reason.
#include "rover_server/behaviors/navigation_behaviors.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rover_server/behaviors/command_factory.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/planning/planning_options.h"
#include "tests/support/fake_drive.h"
#include "tests/support/recording_publisher.h"

namespace rover {
namespace {

using testing::FakeDrive;

// A camera that sees a uniform grey wall of nothing: every terrain map comes back empty.
class BlankCamera : public StereoCameraInterface {
 public:
  StatusOr<StereoFrame> Capture() override {
    ++captures;
    StereoFrame f;
    f.left = cv::Mat(243, 256, CV_8UC1, cv::Scalar(120));
    f.right = f.left.clone();
    return f;
  }
  int captures = 0;
};

struct Harness {
  FakeDrive drive;
  BlankCamera camera;
  RoverHardware hardware;
  RoverStateStore state;
  std::unique_ptr<PerceptionService> perception;
  NavigationServices services;
  NavigationSetup setup;
  bool cancel = false;
  BehaviorContext context;
  explicit Harness(Pose2 start = {1.0, 1.0, 0.0}) : state(start) {
    hardware.drive = &drive;
    hardware.stereo = &camera;
    proto::PerceptionOptions options = DefaultPerceptionOptions();
    options.set_look_after_motion(false);
    auto made = PerceptionService::Create(options, std::string(ROVER_SOURCE_DIR) + "/deploy");
    EXPECT_TRUE(made.ok()) << made.status().message();
    if (made.ok()) perception = std::move(made).value();
    setup.planning = DefaultPlanningOptions();
    setup.services = &services;
    context.hardware = &hardware;
    context.state = &state;
    context.perception = perception.get();
    context.report_progress = [](double) {};
    context.cancelled = [this] { return cancel; };
  }
  proto::Command Goto(double x, double y) const {
    proto::Command c;
    c.mutable_goto_()->set_x_m(x);
    c.mutable_goto_()->set_y_m(y);
    return c;
  }
  Outcome Run(const proto::Command& c) {
    BehaviorOrRejection made = MakeNavigationBehavior(c, setup);
    EXPECT_TRUE(made.behavior) << made.message;
    if (!made.behavior) return Outcome::Failed(made.reason, made.message);
    return made.behavior->Run(context);
  }
};

TEST(NavigationBehaviorsTest, AnEmptyTerrainMapStopsGotoBeforeAnyMotion) {
  Harness h;
  const Outcome out = h.Run(h.Goto(3.0, 1.0));
  EXPECT_EQ(out.state, proto::ACK_FAILED);
  EXPECT_EQ(out.reason, proto::REASON_NO_TERRAIN_MAP) << out.message;
  EXPECT_GE(h.camera.captures, 1);
  EXPECT_TRUE(h.drive.calls().empty());
  EXPECT_TRUE(out.has_navigation_result);
}

TEST(NavigationBehaviorsTest, AnEmptyTerrainMapStopsRoamBeforeAnyMotion) {
  Harness h;
  proto::Command c;
  c.mutable_roam()->set_steps(10);
  const Outcome out = h.Run(c);
  EXPECT_EQ(out.reason, proto::REASON_NO_TERRAIN_MAP) << out.message;
  EXPECT_TRUE(h.drive.calls().empty());
}

TEST(NavigationBehaviorsTest, ANonFiniteEstimateStopsGotoAndRoamWithTheirReason) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const Pose2 start : {Pose2{nan, 1.0, 0.0}, Pose2{1.0, 1.0, nan}}) {
    Harness h(start);
    Outcome out = h.Run(h.Goto(3.0, 1.0));
    EXPECT_EQ(out.reason, proto::REASON_NO_ESTIMATE) << out.message;
    proto::Command roam;
    roam.mutable_roam()->set_steps(3);
    out = h.Run(roam);
    EXPECT_EQ(out.reason, proto::REASON_NO_ESTIMATE) << out.message;
    EXPECT_TRUE(h.drive.calls().empty());
  }
}

TEST(NavigationBehaviorsTest, WithoutCamerasGotoFailsRatherThanDriveBlind) {
  Harness h;
  h.context.perception = nullptr;
  const Outcome out = h.Run(h.Goto(3.0, 1.0));
  EXPECT_EQ(out.state, proto::ACK_FAILED);
  EXPECT_EQ(out.reason, proto::REASON_HARDWARE_FAULT);
  EXPECT_TRUE(h.drive.calls().empty());
}

TEST(NavigationBehaviorsTest, ACancelBeforeTheFirstStepMovesNothing) {
  Harness h;
  h.cancel = true;
  const Outcome out = h.Run(h.Goto(3.0, 1.0));
  EXPECT_EQ(out.state, proto::ACK_CANCELLED);
  EXPECT_TRUE(h.drive.calls().empty());
}

TEST(NavigationBehaviorsTest, TheBoundaryRejectsGoalsOutsideTheYardOrInsideAnObstacle) {
  Harness h;
  ASSERT_TRUE(h.services.AddOperatorObstacle(3.0, 3.0, 0.5).ok());
  ASSERT_TRUE(h.services.AddOperatorObstacle(3.6, 3.0, 0.5).ok());  // overlapping
  struct Case {
    double x, y;
    proto::Reason reason;
  } cases[] = {{6.5, 1.0, proto::REASON_GOAL_OUTSIDE_YARD}, {1.0, -2.0, proto::REASON_GOAL_OUTSIDE_YARD},
               {3.0, 3.0, proto::REASON_GOAL_IN_OBSTACLE}, {3.3, 3.0, proto::REASON_GOAL_IN_OBSTACLE}};
  for (const Case& c : cases) {
    BehaviorOrRejection made = MakeNavigationBehavior(h.Goto(c.x, c.y), h.setup);
    EXPECT_FALSE(made.behavior) << c.x << "," << c.y;
    EXPECT_EQ(made.reason, c.reason) << c.x << "," << c.y << ": " << made.message;
  }
  EXPECT_TRUE(MakeNavigationBehavior(h.Goto(1.0, 5.0), h.setup).behavior);
  // Through the factory the server uses: without navigation services, a clear refusal.
  BehaviorOrRejection none = MakeBehavior(h.Goto(1.0, 5.0), proto::DriveOptions(), nullptr, nullptr);
  EXPECT_FALSE(none.behavior);
  EXPECT_EQ(none.reason, proto::REASON_INTERNAL);
}

TEST(NavigationServicesTest, OperatorObstaclesAreValidatedAndCounted) {
  NavigationServices services(YardBounds{4.0, 5.0, "small"});
  EXPECT_FALSE(services.AddOperatorObstacle(4.5, 1.0, 0.2).ok());   // outside x
  EXPECT_FALSE(services.AddOperatorObstacle(1.0, 1.0, 0.0).ok());   // no radius
  EXPECT_FALSE(services.AddOperatorObstacle(1.0, 1.0, 3.5).ok());   // too large
  EXPECT_FALSE(services.AddOperatorObstacle(1.0, std::nan(""), 0.2).ok());
  auto id = services.AddOperatorObstacle(1.0, 4.5, 0.2);
  ASSERT_TRUE(id.ok());
  EXPECT_EQ(services.OperatorObstacles().size(), 1u);
  EXPECT_EQ(services.Status().obstacles_size(), 1);
  for (std::size_t i = 1; i < NavigationServices::kMaxOperatorObstacles; ++i) {
    ASSERT_TRUE(services.AddOperatorObstacle(2.0, 2.0, 0.1).ok());
  }
  EXPECT_FALSE(services.AddOperatorObstacle(2.0, 2.0, 0.1).ok());  // the limit
  EXPECT_EQ(services.ClearOperatorObstacles(), NavigationServices::kMaxOperatorObstacles);
  EXPECT_TRUE(services.OperatorObstacles().empty());
  EXPECT_EQ(services.yard().ToProto().outline_size(), 4);
}

TEST(RegistrationRefusalLogTest, ARunOfRefusalsIsOneWarningThenCountsAndTheRecovery) {
  RegistrationRefusalLog log(/*summary_every=*/10);
  testing::RecordingPublisher publisher;
  RegistrationReport refused;
  refused.registered = true;
  refused.summary = "registration refused: 12 pairs, fewer than 50";
  RegistrationReport fused;
  fused.registered = fused.fused = true;
  RegistrationReport nothing;  // no previous map: not a refusal
  log.Note(fused, 1, &publisher);
  log.Note(nothing, 2, &publisher);
  EXPECT_TRUE(publisher.events.empty());
  for (std::uint64_t frame = 3; frame < 3 + 25; ++frame) log.Note(refused, frame, &publisher);
  // 25 refusals: the first, then the 10th and the 20th as counts.
  ASSERT_EQ(publisher.events.size(), 3u);
  EXPECT_EQ(publisher.events[0].severity, proto::SEVERITY_WARNING_LO);
  EXPECT_NE(publisher.events[0].text.find("frame 3: registration refused: 12 pairs"), std::string::npos);
  EXPECT_NE(publisher.events[1].text.find("10 registrations refused since frame 3"), std::string::npos)
      << publisher.events[1].text;
  EXPECT_NE(publisher.events[2].text.find("20 registrations refused since frame 3"), std::string::npos);
  log.Note(fused, 28, &publisher);
  ASSERT_EQ(publisher.events.size(), 4u);
  EXPECT_EQ(publisher.events[3].severity, proto::SEVERITY_ACTIVITY_LO);
  EXPECT_NE(publisher.events[3].text.find("fused again after 25 registrations refused since frame 3"),
            std::string::npos)
      << publisher.events[3].text;
  EXPECT_EQ(log.refused_in_a_row(), 0u);
  // A new run starts a new warning.
  log.Note(refused, 29, &publisher);
  ASSERT_EQ(publisher.events.size(), 5u);
  EXPECT_NE(publisher.events[4].text.find("frame 29: registration refused"), std::string::npos);
  log.Note(refused, 30, nullptr);  // no publisher: nothing to tell, nothing breaks
}

}  // namespace
}  // namespace rover
