// Each injected fault against the safety monitor in the drive and arm behaviors, on the simulated
// rover with its cameras, terrain maps and estimator: a stop with the reason within one cycle
// (the first step that meets the fault, or the look before it), no collision, no NaN pose.
#include "rover_server/behaviors/safety_monitor.h"

#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/command_factory.h"
#include "rover_server/behaviors/drive_behaviors.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/safety_options.h"
#include "rover_server/sim/sim_rover.h"
#include "tests/support/flat_arm_yard.h"
#include "tests/support/loopback_server.h"
#include "tests/support/recording_publisher.h"

namespace rover {
namespace {

using testing::YardRock;

// The simulated rover on a flat yard with rocks placed around it, the rover's cameras, maps and
// estimator, and the deploy configuration's safety options.
struct FaultYard {
  proto::RoverConfig config = testing::TestConfig();
  std::unique_ptr<SimRover> sim;
  std::unique_ptr<PerceptionService> perception;
  std::unique_ptr<RoverStateStore> state;
  std::unique_ptr<testing::RecordingPublisher> publisher;
  proto::SafetyOptions safety = DefaultSafetyOptions();
  BehaviorContext context;

  // On the flat yard with `rocks` placed around the rover.
  explicit FaultYard(const std::vector<YardRock>& rocks = {}) : FaultYard(std::move(*testing::FlatYard(0.3, rocks))) {}
  // On a yard of the deploy folder, from its start pose (`seed`: the drive's and cameras' noise).
  FaultYard(const std::string& deploy_world, std::uint64_t seed)
      : FaultYard(SimWorld::LoadFile(std::string(ROVER_SOURCE_DIR) + "/deploy/worlds/" + deploy_world).value(), seed) {}
  explicit FaultYard(SimWorld world, std::uint64_t seed = 1) {
    config.mutable_sim()->set_ideal_drive(false);
    config.mutable_sim()->set_seed(seed);
    config.mutable_perception()->set_look_after_motion(true);
    config.mutable_sim_drive()->mutable_rocks()->set_snag_probability(0.0);
    auto made = SimRover::Create(config, std::move(world), "yard");
    EXPECT_TRUE(made.ok()) << made.status().message();
    sim = std::move(made).value();
    auto p = PerceptionService::Create(config.perception(), std::string(ROVER_SOURCE_DIR) + "/deploy");
    EXPECT_TRUE(p.ok()) << p.status().message();
    perception = std::move(p).value();
    state = std::make_unique<RoverStateStore>(sim->start_pose(), config.estimation());
    publisher = std::make_unique<testing::RecordingPublisher>(dynamic_cast<SimDrive*>(&sim->drive()), "safety");
    context.hardware = &sim->hardware();
    context.state = state.get();
    context.perception = perception.get();
    context.publisher = publisher.get();
    context.safety = &safety;
    context.report_progress = [](double) {};
    context.cancelled = [] { return false; };
  }
  const SimDrive& drive() const { return *dynamic_cast<const SimDrive*>(&sim->drive()); }
  void ExpectSafe() const {
    EXPECT_EQ(drive().stats().collisions, 0);
    EXPECT_TRUE(state->Snapshot().T_world_rover.IsFinite());
    EXPECT_TRUE(state->Snapshot().covariance.allFinite());
  }
};

proto::DriveOptions Drive() {
  proto::DriveOptions d;
  d.set_increment_m(0.2);
  d.set_increment_deg(10);
  return d;
}

TEST(SafetyMonitorTest, NormalDrivesAndTurnsOnTheRoamingYardRaiseNoSafetyEvent) {
  for (std::uint64_t seed : {1, 2, 3}) {
    FaultYard yard("roaming_yard.textproto", seed);
    const Outcome drive = DriveDistanceBehavior(0.6, Drive()).Run(yard.context);
    EXPECT_EQ(drive.state, proto::ACK_COMPLETED) << "seed " << seed << ": " << drive.message;
    const Outcome turn = RotateBehavior(-30.0, Drive()).Run(yard.context);
    EXPECT_EQ(turn.state, proto::ACK_COMPLETED) << "seed " << seed << ": " << turn.message;
    for (const auto& e : yard.publisher->events) ADD_FAILURE() << "seed " << seed << ": " << e.text;
    yard.ExpectSafe();
  }
}

TEST(SafetyMonitorTest, OnAFeaturelessPlainAManualDriveIsWarnedAndAnAutonomousOneStops) {
  FaultYard yard;  // the flat yard: no texture, no terrain-map points, every registration refused
  const Outcome outcome = DriveDistanceBehavior(0.8, Drive()).Run(yard.context);
  EXPECT_EQ(outcome.state, proto::ACK_COMPLETED) << outcome.message;
  ASSERT_EQ(yard.publisher->events.size(), 1u);
  EXPECT_EQ(yard.publisher->events[0].severity, proto::SEVERITY_WARNING_LO);
  EXPECT_NE(yard.publisher->events[0].text.find("carries on by dead reckoning"), std::string::npos);

  SafetyMonitor autonomous(yard.safety, &yard.context, /*autonomous=*/true);
  const SafetyStep step{false, 0.2, 5.0};
  SafetyVerdict v;
  int looks = 0;
  for (; looks < 5 && v.ok(); ++looks) {
    ASSERT_TRUE(autonomous.BeforeStep(step).ok());
    v = autonomous.AfterStep(step, yard.sim->drive().Forward(5.0));
  }
  EXPECT_EQ(v.reason, proto::REASON_REGISTRATION_LOST) << v.message;
  EXPECT_EQ(looks, 3);
}

// A registration whose maps do not constrain the motion (degenerate pairs, too little information)
// says nothing against the odometry: with dead_reckon_when_featureless an autonomous run goes on by
// dead reckoning over any number of them. Refusals that contradict the odometry (a residual above
// the bound) still stop it after max_refused_registrations running.
TEST(SafetyMonitorTest, AnAutonomousRunDeadReckonsOverUndeterminedRegistrationsButStopsOnContradictingOnes) {
  FaultYard yard;
  auto look_with = [](bool underdetermined) {
    PerceptionService::LookResult look;
    look.left = cv::Mat(243, 256, CV_8UC1, cv::Scalar(128));  // a clean camera: no noise to fault on
    look.registration.registered = true;
    look.registration.iterations = 4;  // it ran
    look.registration.underdetermined = underdetermined;
    look.registration.summary = underdetermined ? "the pairs do not determine a motion (29 pairs)"
                                                : "residual 40.0 mm above 30.0 mm";
    return StatusOr<PerceptionService::LookResult>(std::move(look));
  };
  SafetyMonitor monitor(yard.safety, &yard.context, /*autonomous=*/true);
  monitor.set_dead_reckon_when_featureless(true);
  for (int i = 0; i < 6; ++i) {
    const SafetyVerdict v = monitor.CheckLook(nullptr, look_with(true));
    EXPECT_TRUE(v.ok()) << "look " << i << ": " << v.message;
  }
  SafetyVerdict v;
  int looks = 0;
  for (; looks < 5 && v.ok(); ++looks) v = monitor.CheckLook(nullptr, look_with(false));
  EXPECT_EQ(v.reason, proto::REASON_REGISTRATION_LOST) << v.message;
  EXPECT_EQ(looks, static_cast<int>(yard.safety.max_refused_registrations()));
}

TEST(SafetyMonitorTest, StuckWheelIsCaughtOnTheFirstStepThenRecoveryGivesUpWithTheReason) {
  FaultYard yard;
  ASSERT_TRUE(yard.sim->faults().SetFault(proto::FAULT_STUCK_WHEEL, true).ok());
  const Outcome outcome = DriveDistanceBehavior(0.6, Drive()).Run(yard.context);
  EXPECT_EQ(outcome.state, proto::ACK_FAILED);
  EXPECT_EQ(outcome.reason, proto::REASON_STUCK) << outcome.message;
  EXPECT_NE(outcome.message.find("gave up after 2 recoveries"), std::string::npos) << outcome.message;
  ASSERT_FALSE(yard.publisher->events.empty());
  EXPECT_NE(yard.publisher->events.front().text.find("stalled"), std::string::npos);
  EXPECT_EQ(yard.publisher->events.front().moves_before, 1);  // seen after the first step
  yard.ExpectSafe();
}

TEST(SafetyMonitorTest, SoftSoilIsSeenByTheRegistrationOnTheFirstStep) {
  FaultYard yard("roaming_yard.textproto", 1);
  ASSERT_TRUE(yard.sim->faults().SetFault(proto::FAULT_SOFT_SOIL, true).ok());
  const Outcome outcome = DriveDistanceBehavior(0.6, Drive()).Run(yard.context);
  EXPECT_EQ(outcome.state, proto::ACK_FAILED);
  EXPECT_EQ(outcome.reason, proto::REASON_STUCK) << outcome.message;
  ASSERT_FALSE(yard.publisher->events.empty());
  EXPECT_EQ(yard.publisher->events.front().moves_before, 1) << yard.publisher->events.front().text;
  yard.ExpectSafe();
}

TEST(SafetyMonitorTest, CameraDropoutStopsBeforeAnyMotion) {
  FaultYard yard;
  ASSERT_TRUE(yard.sim->faults().SetFault(proto::FAULT_CAMERA_DROPOUT, true).ok());
  const Outcome outcome = DriveDistanceBehavior(0.6, Drive()).Run(yard.context);
  EXPECT_EQ(outcome.state, proto::ACK_FAILED);
  EXPECT_EQ(outcome.reason, proto::REASON_CAMERA_FAULT);
  EXPECT_NE(outcome.message.find("dropout"), std::string::npos) << outcome.message;
  EXPECT_EQ(yard.drive().stats().moves, 0);
  ASSERT_EQ(yard.publisher->events.size(), 1u);
  EXPECT_EQ(yard.publisher->events[0].severity, proto::SEVERITY_WARNING_HI);
  yard.ExpectSafe();
}

TEST(SafetyMonitorTest, CameraDropoutMidTurnStopsAfterThatStep) {
  FaultYard yard;
  yard.sim->faults().SetFault(proto::FAULT_CAMERA_DROPOUT, true);
  const Outcome outcome = RotateBehavior(30.0, Drive()).Run(yard.context);
  EXPECT_EQ(outcome.reason, proto::REASON_CAMERA_FAULT);
  EXPECT_EQ(yard.drive().stats().moves, 1);  // one 10 deg step, then the look that failed
  yard.ExpectSafe();
}

TEST(SafetyMonitorTest, CameraNoiseIsACameraFault) {
  FaultYard yard;
  ASSERT_TRUE(yard.sim->faults().SetFault(proto::FAULT_CAMERA_NOISE, true).ok());
  const Outcome outcome = DriveDistanceBehavior(0.4, Drive()).Run(yard.context);
  EXPECT_EQ(outcome.reason, proto::REASON_CAMERA_FAULT);
  EXPECT_NE(outcome.message.find("noise"), std::string::npos) << outcome.message;
  EXPECT_EQ(yard.drive().stats().moves, 0);
  yard.ExpectSafe();
}

TEST(SafetyMonitorTest, ImageNoiseEstimateSeparatesCleanFromFaultyCameras) {
  FaultYard yard;
  auto clean = yard.sim->hardware().stereo->Capture();
  ASSERT_TRUE(clean.ok());
  yard.sim->faults().SetFault(proto::FAULT_CAMERA_NOISE, true);
  auto noisy = yard.sim->hardware().stereo->Capture();
  ASSERT_TRUE(noisy.ok());
  const double clean_sigma = EstimateImageNoiseSigma(clean->left), noisy_sigma = EstimateImageNoiseSigma(noisy->left);
  std::printf("image noise: clean %.2f, injected %.2f grey levels\n", clean_sigma, noisy_sigma);
  EXPECT_LT(clean_sigma, yard.safety.max_image_noise_sigma() / 2);
  EXPECT_GT(noisy_sigma, 2 * yard.safety.max_image_noise_sigma());
}

TEST(SafetyMonitorTest, AHazardAheadStopsTheDriveBeforeItMovesIntoIt) {
  // A 20 cm rock 0.75 m ahead: the body's front (0.30 m) would reach it in the second step.
  FaultYard yard({{0.75, 0.0, 0.12, 0.10, 0.02, false}});
  const Outcome outcome = DriveDistanceBehavior(1.0, Drive()).Run(yard.context);
  EXPECT_EQ(outcome.state, proto::ACK_FAILED);
  EXPECT_EQ(outcome.reason, proto::REASON_HAZARD) << outcome.message;
  yard.ExpectSafe();
  EXPECT_FALSE(yard.drive().WouldCollideAt(*yard.drive().TruePose()));
}

TEST(SafetyMonitorTest, ArmEncoderFaultStopsTheRoutineBeforeTheArmMoves) {
  FaultYard yard;
  auto arm = MakeArmServices(&yard.sim->hardware(), yard.state.get(), yard.config.manipulation());
  ASSERT_TRUE(arm.ok()) << arm.status().message();
  ASSERT_TRUE(*arm);
  ASSERT_TRUE((*arm)->controller->Home({}).ok());
  EXPECT_TRUE(CheckArmEncoders(*(*arm)->controller).ok()) << CheckArmEncoders(*(*arm)->controller).message;
  yard.sim->faults().SetFault(proto::FAULT_ARM_ENCODER, true);
  proto::Command image;
  auto* p = image.mutable_image_sample()->mutable_target()->mutable_point_rover_m();
  p->set_x_m(0.62);
  p->set_y_m(0.0);
  p->set_z_m(0.0);
  BehaviorOrRejection made = MakeArmBehavior(image, arm->get());
  ASSERT_TRUE(made.behavior) << made.message;
  const JointAngles before = yard.sim->arm().TrueJoints();
  const Outcome outcome = made.behavior->Run(yard.context);
  EXPECT_EQ(outcome.state, proto::ACK_FAILED);
  EXPECT_EQ(outcome.reason, proto::REASON_ARM_FAULT) << outcome.message;
  EXPECT_NE(outcome.message.find("joint 2"), std::string::npos) << outcome.message;
  EXPECT_EQ(yard.sim->arm().TrueJoints(), before);
  ASSERT_EQ(yard.publisher->events.size(), 1u);
}

TEST(SafetyMonitorTest, ADisabledMonitorLeavesTheDriveAsItWas) {
  FaultYard yard;
  yard.safety.set_enabled(false);
  yard.sim->faults().SetFault(proto::FAULT_SOFT_SOIL, true);
  EXPECT_EQ(DriveDistanceBehavior(0.4, Drive()).Run(yard.context).state, proto::ACK_COMPLETED);
}

TEST(SafetyOptionsTest, DefaultsAreValidAndTheDeployFileStatesThem) {
  EXPECT_TRUE(ValidateSafetyOptions(DefaultSafetyOptions()).ok());
  const proto::RoverConfig config = testing::TestConfig();
  EXPECT_EQ(config.safety().SerializeAsString(), DefaultSafetyOptions().SerializeAsString());
  proto::SafetyOptions bad = DefaultSafetyOptions();
  bad.set_min_progress_fraction(1.5);
  EXPECT_NE(ValidateSafetyOptions(bad).message().find("min_progress_fraction"), std::string::npos);
  bad = DefaultSafetyOptions();
  bad.set_hazard_height_m(std::nan(""));
  EXPECT_FALSE(ValidateSafetyOptions(bad).ok());
}

}  // namespace
}  // namespace rover
