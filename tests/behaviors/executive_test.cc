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
#include "tests/support/loopback_server.h"

namespace rover {
namespace {

class EventLog : public PublisherInterface {
 public:
  void PublishData(const proto::Envelope&) override {}
  void PublishEvent(proto::Severity severity, const std::string& source, const std::string& text) override {
    std::lock_guard<std::mutex> lock(mutex_);
    events.push_back({severity, source, text});
  }
  struct Seen {
    proto::Severity severity;
    std::string source, text;
  };
  std::vector<Seen> events;

 private:
  std::mutex mutex_;
};

// The simulated rover in the thesis 4.6 sample field (deploy/worlds/sample_field.textproto), with
// the deploy configuration's perception, planning, safety and arm options, the arm homed.
struct ExecutiveYard {
  proto::RoverConfig config = testing::TestConfig();
  std::unique_ptr<SimRover> sim;
  std::unique_ptr<PerceptionService> perception;
  std::unique_ptr<RoverStateStore> state;
  std::unique_ptr<ArmServices> arm;
  std::unique_ptr<NavigationServices> services;
  EventLog events;
  proto::SafetyOptions safety = DefaultSafetyOptions();
  BehaviorContext context;

  explicit ExecutiveYard(const std::string& world_file = "sample_field.textproto", std::uint64_t seed = 1) {
    config.mutable_sim()->set_ideal_drive(false);
    config.mutable_sim()->set_seed(seed);
    config.mutable_sim()->set_real_time_factor(0.0);
    config.mutable_sim_drive()->mutable_rocks()->set_snag_probability(0.0);
    auto world = SimWorld::LoadFile(std::string(ROVER_SOURCE_DIR) + "/deploy/worlds/" + world_file);
    EXPECT_TRUE(world.ok()) << world.status().message();
    auto made = SimRover::Create(config, std::move(world).value(), "yard");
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

}  // namespace
}  // namespace rover
