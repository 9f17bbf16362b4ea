// The executive (fig. 3.31's cycle) on the simulated rover with its cameras, terrain maps,
// estimator, segmentation and MicroArm-I: roaming with acquisition end to end, a goal, the
// boundary's refusals, and each injected fault ending the run with a reason within one cycle.
#include "rover_server/behaviors/executive.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/safety_options.h"
#include "rover_server/sim/sim_drive.h"
#include "rover_server/sim/sim_rover.h"
#include "tests/support/flat_arm_yard.h"
#include "tests/support/loopback_server.h"
#include "tests/support/recording_publisher.h"

namespace rover {
namespace {

// The simulated rover in the thesis 4.6 sample field (deploy/worlds/sample_field.textproto), with
// the deploy configuration's perception, planning, safety and arm options, the arm homed.
struct ExecutiveYard {
  proto::RoverConfig config = testing::TestConfig();
  std::unique_ptr<SimRover> sim;
  std::unique_ptr<PerceptionService> perception;
  std::unique_ptr<RoverStateStore> state;
  std::unique_ptr<ArmServices> arm;
  std::unique_ptr<NavigationServices> services;
  testing::RecordingPublisher events;
  proto::SafetyOptions safety = DefaultSafetyOptions();
  BehaviorContext context;

  explicit ExecutiveYard(const std::string& world_file = "sample_field.textproto", std::uint64_t seed = 1)
      : ExecutiveYard(SimWorld::LoadFile(std::string(ROVER_SOURCE_DIR) + "/deploy/worlds/" + world_file).value(), seed) {}
  // `segmentation_reach_m`: how far ahead the segmentation's workspace reaches (0: the deploy
  // configuration's).
  ExecutiveYard(SimWorld world, std::uint64_t seed, double segmentation_reach_m = 0.0) {
    config.mutable_sim()->set_ideal_drive(false);
    config.mutable_sim()->set_seed(seed);
    config.mutable_sim()->set_real_time_factor(0.0);
    config.mutable_sim_drive()->mutable_rocks()->set_snag_probability(0.0);
    if (segmentation_reach_m > 0.0) {
      config.mutable_perception()->mutable_segmentation()->set_workspace_x_max_m(segmentation_reach_m);
    }
    auto made = SimRover::Create(config, std::move(world), "yard");
    EXPECT_TRUE(made.ok()) << made.status().message();
    sim = std::move(made).value();
    auto p = PerceptionService::Create(config.perception(), std::string(ROVER_SOURCE_DIR) + "/deploy");
    EXPECT_TRUE(p.ok()) << p.status().message();
    perception = std::move(p).value();
    state = std::make_unique<RoverStateStore>(sim->start_pose(), config.estimation());
    auto a = MakeArmServices(&sim->hardware(), state.get(), config.manipulation());
    EXPECT_TRUE(a.ok()) << a.status().message();
    arm = std::move(a).value();
    EXPECT_TRUE(arm && arm->controller->Home({}).ok());
    const SimWorld& w = sim->world();
    services = std::make_unique<NavigationServices>(YardBounds{w.size_x_m(), w.size_y_m(), w.spec().name()});
    context.hardware = &sim->hardware();
    context.state = state.get();
    context.perception = perception.get();
    context.publisher = &events;
    context.safety = &safety;
    context.report_progress = [](double) {};
    context.cancelled = [] { return false; };
  }

  ExecutiveSetup Setup() {
    ExecutiveSetup setup;
    setup.navigation.planning = config.planning();
    setup.navigation.services = services.get();
    setup.arm = arm.get();
    setup.options = DefaultExecutiveOptions();
    return setup;
  }
  BehaviorOrRejection Make(const proto::AutonomyStart& start, const ExecutiveSetup& setup) {
    proto::Command c;
    *c.mutable_autonomy_start() = start;
    return MakeExecutiveBehavior(c, setup, perception->interest_options());
  }
  const SimDrive& drive() const { return *dynamic_cast<const SimDrive*>(&sim->drive()); }
  void ExpectSafe() const {
    EXPECT_EQ(drive().stats().collisions, 0);
    EXPECT_TRUE(state->Snapshot().T_world_rover.IsFinite());
    EXPECT_TRUE(state->Snapshot().covariance.allFinite());
  }
};

TEST(ExecutiveTest, RoamsTheSampleFieldAndAcquiresInterestingSamplesEndToEnd) {
  ExecutiveYard yard;
  ExecutiveSetup setup = yard.Setup();
  std::vector<proto::ExecutiveStepRecord> steps;
  std::vector<ExecutiveSampleAttempt> attempts;
  int segmented = 0, drive_steps = 0;
  setup.hooks.on_step = [&](const proto::ExecutiveStepRecord& r) { steps.push_back(r); };
  setup.hooks.on_attempt = [&](const ExecutiveSampleAttempt& a) { attempts.push_back(a); };
  setup.hooks.on_segmented = [&](const ExecutiveSegmentedView& v) {
    ++segmented;
    EXPECT_NE(v.segmentation, nullptr);
    // Before the rover moves again: the estimate at capture is where the rover still is.
    EXPECT_NEAR(v.estimate.x_m, yard.state->Snapshot().T_world_rover.x_m, 1e-9);
  };
  setup.hooks.on_drive_step = [&](const NavigationStepRecord&) { ++drive_steps; };
  ExecutiveStatusBoard board;
  setup.board = &board;
  proto::AutonomyStart start;
  start.set_max_steps(40);
  BehaviorOrRejection made = yard.Make(start, setup);
  ASSERT_TRUE(made.behavior) << made.message;
  EXPECT_TRUE(made.behavior->Autonomous());
  const Outcome outcome = made.behavior->Run(yard.context);
  ASSERT_TRUE(outcome.has_autonomy_status);
  const proto::AutonomyStatus& status = outcome.autonomy_status;
  std::printf("%u steps: %u routines, %u acquired, %u interesting left, %u below the threshold, cache %.0f%%, "
              "%.1f ms a cycle (median)\n",
              status.step(), status.attempts(), status.acquired(), status.skipped_interesting(),
              status.left_uninteresting(), 100.0 * status.cache_fill(), status.cycle_ms_median());
  EXPECT_EQ(outcome.state, proto::ACK_COMPLETED) << outcome.message;
  EXPECT_TRUE(status.end_cause() == proto::AUTONOMY_END_STEPS_DONE || status.end_cause() == proto::AUTONOMY_END_CACHE_FULL)
      << proto::AutonomyEndCause_Name(status.end_cause()) << ": " << status.end_message();
  EXPECT_EQ(status.request().module(), proto::SAMPLE_MODULE_ACQUIRE);  // the default, resolved
  EXPECT_FALSE(status.running());
  EXPECT_EQ(steps.size(), status.end_cause() == proto::AUTONOMY_END_STEPS_DONE ? 40u : steps.size());
  EXPECT_GE(segmented, static_cast<int>(steps.size()));
  EXPECT_GE(status.attempts(), 1u);
  EXPECT_GE(status.acquired(), 1u);
  EXPECT_EQ(attempts.size(), status.attempts());
  int succeeded = 0;
  for (const ExecutiveSampleAttempt& a : attempts) succeeded += a.success;
  EXPECT_EQ(static_cast<std::uint32_t>(succeeded), status.successes());
  EXPECT_EQ(yard.arm->controller->cache().sample_ids().size(), status.acquired());
  EXPECT_GT(status.cache_fill(), 0.0);
  EXPECT_GT(drive_steps, 20);
  EXPECT_EQ(status.collisions(), 0u);
  EXPECT_LE(status.recent_steps_size(), 20);
  EXPECT_GT(status.cycle_ms_median(), 0.0);
  EXPECT_EQ(board.Get().SerializeAsString(), status.SerializeAsString());
  yard.ExpectSafe();
  for (const auto& e : yard.events.events) {
    EXPECT_NE(e.severity, proto::SEVERITY_WARNING_HI) << e.source << ": " << e.text;
  }
}

TEST(ExecutiveTest, WithAGoalThePotentialFlowPlannerTakesTheRoverThereWhileItSamples) {
  ExecutiveYard yard;
  ExecutiveSetup setup = yard.Setup();
  int attempts = 0;
  setup.hooks.on_attempt = [&](const ExecutiveSampleAttempt&) { ++attempts; };
  proto::AutonomyStart start;
  start.mutable_goal()->set_x_m(2.2);
  start.mutable_goal()->set_y_m(2.2);
  start.set_max_steps(120);
  BehaviorOrRejection made = yard.Make(start, setup);
  ASSERT_TRUE(made.behavior) << made.message;
  const Outcome outcome = made.behavior->Run(yard.context);
  ASSERT_TRUE(outcome.has_autonomy_status);
  EXPECT_EQ(outcome.state, proto::ACK_COMPLETED) << outcome.message;
  EXPECT_EQ(outcome.autonomy_status.end_cause(), proto::AUTONOMY_END_GOAL_REACHED) << outcome.message;
  EXPECT_EQ(outcome.autonomy_status.request().goal_tolerance_m(), 0.3);  // the navigation default, resolved
  const Pose2 truth = *yard.sim->hardware().ground_truth->TruePose();
  EXPECT_LT(std::hypot(truth.x_m - 2.2, truth.y_m - 2.2), 0.6) << truth.x_m << ", " << truth.y_m;
  EXPECT_EQ(static_cast<std::uint32_t>(attempts), outcome.autonomy_status.attempts());
  yard.ExpectSafe();
}

TEST(ExecutiveTest, ASampleOutOfTheArmsReachIsApproachedAndSegmentedAgainBeforeTheArmReachesOut) {
  // A 5 cm sample 1.05 m ahead on flat ground: the segmentation (its workspace stretched to 1.15 m
  // ahead) finds it, the arm cannot reach it from here.
  ExecutiveYard yard(std::move(*testing::FlatYard(0.3, {{1.05, 0.0, 0.025, 0.02, 0.005, true}})), 1, 1.15);
  ExecutiveSetup setup = yard.Setup();
  std::vector<proto::ExecutiveStepRecord> steps;
  std::vector<ExecutiveSampleAttempt> attempts;
  setup.hooks.on_step = [&](const proto::ExecutiveStepRecord& r) { steps.push_back(r); };
  setup.hooks.on_attempt = [&](const ExecutiveSampleAttempt& a) { attempts.push_back(a); };
  proto::AutonomyStart start;
  start.set_max_steps(6);
  BehaviorOrRejection made = yard.Make(start, setup);
  ASSERT_TRUE(made.behavior) << made.message;
  const Outcome outcome = made.behavior->Run(yard.context);
  EXPECT_EQ(outcome.state, proto::ACK_COMPLETED) << outcome.message;
  ASSERT_GE(steps.size(), 2u);
  EXPECT_NE(steps[0].decided().find("approaching"), std::string::npos) << steps[0].decided();
  EXPECT_TRUE(attempts.empty() || attempts[0].step > 0) << "the arm reached out before the approach";
  ASSERT_EQ(attempts.size(), 1u);
  EXPECT_TRUE(attempts[0].success) << attempts[0].message;
  EXPECT_EQ(outcome.autonomy_status.acquired(), 1u);
  yard.ExpectSafe();
}

TEST(ExecutiveTest, TheSampleModuleIsReplaceableByImaging) {
  ExecutiveYard yard;
  ExecutiveSetup setup = yard.Setup();
  std::vector<ExecutiveSampleAttempt> attempts;
  setup.hooks.on_attempt = [&](const ExecutiveSampleAttempt& a) { attempts.push_back(a); };
  proto::AutonomyStart start;
  start.set_max_steps(40);
  start.set_module(proto::SAMPLE_MODULE_IMAGE);
  BehaviorOrRejection made = yard.Make(start, setup);
  ASSERT_TRUE(made.behavior) << made.message;
  const Outcome outcome = made.behavior->Run(yard.context);
  EXPECT_EQ(outcome.state, proto::ACK_COMPLETED) << outcome.message;
  ASSERT_FALSE(attempts.empty());
  for (const ExecutiveSampleAttempt& a : attempts) EXPECT_EQ(a.module, proto::SAMPLE_MODULE_IMAGE);
  EXPECT_GE(outcome.autonomy_status.successes(), 1u);
  EXPECT_EQ(outcome.autonomy_status.acquired(), 0u);  // imaged, not picked up
  EXPECT_TRUE(yard.arm->controller->cache().sample_ids().empty());
  yard.ExpectSafe();
}

TEST(ExecutiveTest, WithAcquisitionOffNothingIsSegmentedAndTheArmStaysStowed) {
  ExecutiveYard yard;
  ExecutiveSetup setup = yard.Setup();
  int segmented = 0;
  setup.hooks.on_segmented = [&](const ExecutiveSegmentedView&) { ++segmented; };
  proto::AutonomyStart start;
  start.set_max_steps(10);
  start.set_module(proto::SAMPLE_MODULE_OFF);
  BehaviorOrRejection made = yard.Make(start, setup);
  ASSERT_TRUE(made.behavior) << made.message;
  const Outcome outcome = made.behavior->Run(yard.context);
  EXPECT_EQ(outcome.state, proto::ACK_COMPLETED) << outcome.message;
  EXPECT_EQ(outcome.autonomy_status.end_cause(), proto::AUTONOMY_END_STEPS_DONE);
  EXPECT_EQ(segmented, 0);
  EXPECT_EQ(outcome.autonomy_status.attempts(), 0u);
}

// A run of `steps` cycles that injects `fault` after cycle `inject_after` (or before the first
// with -1); what the run ended on, and the cycle the fault was injected after.
struct FaultRun {
  Outcome outcome;
  std::vector<proto::ExecutiveStepRecord> steps;
  int drive_steps_after_injection = 0;
  bool injected = false;
};

FaultRun RunWithFault(ExecutiveYard& yard, proto::FaultKind fault, int inject_after, proto::SampleModule module,
                      std::uint32_t steps = 30) {
  FaultRun run;
  ExecutiveSetup setup = yard.Setup();
  auto inject = [&] {
    EXPECT_TRUE(yard.sim->faults().SetFault(fault, true).ok());
    run.injected = true;
  };
  if (inject_after < 0) inject();
  setup.hooks.on_step = [&](const proto::ExecutiveStepRecord& r) {
    run.steps.push_back(r);
    if (!run.injected && static_cast<int>(r.step()) == inject_after) inject();
  };
  setup.hooks.on_drive_step = [&](const NavigationStepRecord&) { run.drive_steps_after_injection += run.injected; };
  proto::AutonomyStart start;
  start.set_max_steps(steps);
  start.set_module(module);
  BehaviorOrRejection made = yard.Make(start, setup);
  EXPECT_TRUE(made.behavior) << made.message;
  if (made.behavior) run.outcome = made.behavior->Run(yard.context);
  return run;
}

void ExpectFaultStop(const FaultRun& run, proto::Reason reason, std::uint32_t stop_step) {
  EXPECT_TRUE(run.injected);
  EXPECT_EQ(run.outcome.state, proto::ACK_FAILED) << run.outcome.message;
  EXPECT_EQ(run.outcome.reason, reason) << proto::Reason_Name(run.outcome.reason) << ": " << run.outcome.message;
  ASSERT_TRUE(run.outcome.has_autonomy_status);
  const proto::AutonomyStatus& status = run.outcome.autonomy_status;
  EXPECT_EQ(status.end_cause(), proto::AUTONOMY_END_FAULT);
  EXPECT_EQ(status.end_reason(), static_cast<int>(reason));
  EXPECT_EQ(status.step(), stop_step) << "the stop came later than the cycle after the fault";
  EXPECT_EQ(status.collisions(), 0u);
}

bool HasEvent(const ExecutiveYard& yard, proto::Severity severity, const std::string& part) {
  for (const auto& e : yard.events.events) {
    if (e.severity == severity && e.text.find(part) != std::string::npos) return true;
  }
  return false;
}

TEST(ExecutiveFaultTest, CameraDropoutStopsTheRunAtTheNextLookWithoutMoving) {
  ExecutiveYard yard;
  const FaultRun run = RunWithFault(yard, proto::FAULT_CAMERA_DROPOUT, 2, proto::SAMPLE_MODULE_ACQUIRE);
  ExpectFaultStop(run, proto::REASON_CAMERA_FAULT, 3);
  EXPECT_EQ(run.drive_steps_after_injection, 0);
  EXPECT_TRUE(HasEvent(yard, proto::SEVERITY_WARNING_HI, "no image"));
  yard.ExpectSafe();
}

TEST(ExecutiveFaultTest, CameraNoiseStopsTheRunAtTheNextLookWithoutMoving) {
  ExecutiveYard yard;
  const FaultRun run = RunWithFault(yard, proto::FAULT_CAMERA_NOISE, 1, proto::SAMPLE_MODULE_ACQUIRE);
  ExpectFaultStop(run, proto::REASON_CAMERA_FAULT, 2);
  EXPECT_EQ(run.drive_steps_after_injection, 0);
  EXPECT_NE(run.outcome.message.find("noise"), std::string::npos) << run.outcome.message;
  yard.ExpectSafe();
}

TEST(ExecutiveFaultTest, ArmEncoderFaultStopsTheRunAtTheNextCycleBeforeTheArmMoves) {
  ExecutiveYard yard;
  const FaultRun run = RunWithFault(yard, proto::FAULT_ARM_ENCODER, 2, proto::SAMPLE_MODULE_ACQUIRE);
  ExpectFaultStop(run, proto::REASON_ARM_FAULT, 3);
  EXPECT_EQ(run.drive_steps_after_injection, 0);
  EXPECT_EQ(run.outcome.autonomy_status.attempts(), 0u);
  EXPECT_TRUE(HasEvent(yard, proto::SEVERITY_WARNING_HI, "arm fault"));
  yard.ExpectSafe();
}

TEST(ExecutiveFaultTest, StuckWheelIsSeenOnTheFirstStepRecoveredFromThenGivenUpWithTheReason) {
  ExecutiveYard yard;
  const FaultRun run = RunWithFault(yard, proto::FAULT_STUCK_WHEEL, -1, proto::SAMPLE_MODULE_OFF);
  EXPECT_EQ(run.outcome.state, proto::ACK_FAILED) << run.outcome.message;
  EXPECT_EQ(run.outcome.reason, proto::REASON_STUCK) << run.outcome.message;
  EXPECT_NE(run.outcome.message.find("gave up after 2 recoveries"), std::string::npos) << run.outcome.message;
  ASSERT_FALSE(run.steps.empty());
  // The first cycle's drive step stalled and was recovered from (back off, another heading).
  EXPECT_NE(run.steps[0].seen().find("stalled"), std::string::npos) << run.steps[0].seen();
  EXPECT_TRUE(HasEvent(yard, proto::SEVERITY_WARNING_LO, "stalled"));
  EXPECT_TRUE(HasEvent(yard, proto::SEVERITY_WARNING_LO, "to try another heading"));
  EXPECT_LE(run.outcome.autonomy_status.step(), 3u);
  EXPECT_EQ(run.outcome.autonomy_status.end_cause(), proto::AUTONOMY_END_FAULT);
  yard.ExpectSafe();
}

TEST(ExecutiveFaultTest, SoftSoilIsSeenByTheRegistrationAfterTheFirstStepAndEndsStuck) {
  ExecutiveYard yard("roaming_yard.textproto", 1);
  const FaultRun run = RunWithFault(yard, proto::FAULT_SOFT_SOIL, -1, proto::SAMPLE_MODULE_OFF);
  EXPECT_EQ(run.outcome.state, proto::ACK_FAILED) << run.outcome.message;
  EXPECT_EQ(run.outcome.reason, proto::REASON_STUCK) << run.outcome.message;
  ASSERT_GE(run.steps.size(), 2u);
  // Step 0 drove; the look that opens step 1 measured the slip and recovered.
  EXPECT_NE(run.steps[1].seen().find("did not move the rover as commanded"), std::string::npos) << run.steps[1].seen();
  EXPECT_TRUE(HasEvent(yard, proto::SEVERITY_WARNING_LO, "slip"));
  yard.ExpectSafe();
}

TEST(ExecutiveFaultTest, AHazardAheadIsNeverDrivenInto) {
  // Roaming the rock field: every step's hazard check and the avoider keep the rover off the rocks.
  ExecutiveYard yard("roaming_yard.textproto", 2);
  const FaultRun run = RunWithFault(yard, proto::FAULT_KIND_UNSPECIFIED, 1000, proto::SAMPLE_MODULE_OFF, 40);
  EXPECT_NE(run.outcome.reason, proto::REASON_COLLISION) << run.outcome.message;
  EXPECT_EQ(run.outcome.autonomy_status.collisions(), 0u);
  yard.ExpectSafe();
}

TEST(ExecutiveBoundaryTest, BadRequestsAreRejectedWithTheReasonAndDefaultsResolved) {
  ExecutiveYard yard;
  ExecutiveSetup setup = yard.Setup();
  auto reject = [&](const proto::AutonomyStart& start, proto::Reason reason, const std::string& says) {
    BehaviorOrRejection made = yard.Make(start, setup);
    EXPECT_FALSE(made.behavior) << says;
    EXPECT_EQ(made.reason, reason) << made.message;
    EXPECT_NE(made.message.find(says), std::string::npos) << made.message;
  };
  proto::AutonomyStart start;
  start.set_max_steps(2001);
  reject(start, proto::REASON_OUT_OF_RANGE, "max_steps 2001");
  start = {};
  start.set_interest_threshold(-1.0);
  reject(start, proto::REASON_OUT_OF_RANGE, "interest threshold");
  start = {};
  start.mutable_goal()->set_x_m(std::nan(""));
  reject(start, proto::REASON_OUT_OF_RANGE, "finite");
  start = {};
  start.mutable_goal()->set_x_m(3.0);
  start.mutable_goal()->set_y_m(3.0);
  start.set_goal_tolerance_m(5.0);
  reject(start, proto::REASON_OUT_OF_RANGE, "tolerance");
  ExecutiveSetup armless = setup;
  armless.arm = nullptr;
  BehaviorOrRejection made = [&] {
    proto::Command c;
    c.mutable_autonomy_start()->set_module(proto::SAMPLE_MODULE_IMAGE);
    return MakeExecutiveBehavior(c, armless, yard.perception->interest_options());
  }();
  EXPECT_FALSE(made.behavior);
  EXPECT_EQ(made.reason, proto::REASON_HARDWARE_FAULT) << made.message;

  // The defaults: the configured module and step count, the segmentation's threshold and beta.
  start = {};
  made = yard.Make(start, setup);
  ASSERT_TRUE(made.behavior) << made.message;
  const proto::AutonomyStart& resolved = static_cast<ExecutiveBehavior*>(made.behavior.get())->status().request();
  EXPECT_EQ(resolved.module(), proto::SAMPLE_MODULE_ACQUIRE);
  EXPECT_EQ(resolved.max_steps(), 172u);
  EXPECT_EQ(resolved.interest_threshold(), yard.perception->interest_options().threshold());
  EXPECT_EQ(resolved.beta(), yard.perception->interest_options().beta());
}

TEST(ExecutiveOptionsTest, DefaultsAreValidTheDeployFileStatesThemAndBadOnesAreNamed) {
  EXPECT_TRUE(ValidateExecutiveOptions(DefaultExecutiveOptions()).ok());
  const proto::RoverConfig config = testing::TestConfig();
  EXPECT_EQ(ResolveExecutiveOptions(config.executive()).SerializeAsString(), DefaultExecutiveOptions().SerializeAsString());
  EXPECT_EQ(config.executive().SerializeAsString(), DefaultExecutiveOptions().SerializeAsString());
  proto::ExecutiveOptions bad = DefaultExecutiveOptions();
  bad.set_approach_distance_m(std::nan(""));
  EXPECT_NE(ValidateExecutiveOptions(bad).message().find("approach_distance_m"), std::string::npos);
  bad = DefaultExecutiveOptions();
  bad.set_module(proto::SAMPLE_MODULE_DEFAULT);
  EXPECT_NE(ValidateExecutiveOptions(bad).message().find("module"), std::string::npos);
}

}  // namespace
}  // namespace rover
