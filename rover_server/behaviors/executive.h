#pragma once

// The executive: fig. 3.31's command cycle as one routine (thesis 3.7, 4.6, 5.5). Each cycle
// looks (stereo pair -> terrain map -> registration -> EKF), optionally segments the left image
// for samples and rates their interest against the cache (eq. 3.27), runs the sample module on
// the most interesting one (approaching it with a short goto first when it lies outside the arm's
// workspace, then segmenting again), and takes one drive step chosen by the reactive avoider
// (roaming) or the potential-flow planner (a designated goal). Every drive step passes the safety
// monitor (safety_monitor.h); every stop says why.

#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "proto/autonomy.pb.h"
#include "proto/commands.pb.h"
#include "proto/segmentation.pb.h"
#include "rover_server/behaviors/behavior.h"
#include "rover_server/behaviors/command_factory.h"
#include "rover_server/behaviors/navigation_behaviors.h"

namespace rover {

struct ArmServices;
struct Segmentation;

struct ExecutiveSampleAttempt {  // one sample-module routine the cycle ran
  std::uint32_t step = 0;
  proto::SampleModule module = proto::SAMPLE_MODULE_ACQUIRE;
  Eigen::Vector3d target_world = Eigen::Vector3d::Zero();  // the sample's estimated position (world frame)
  double interest = 0.0;
  bool success = false;
  proto::Reason reason = proto::REASON_NONE;  // when not
  std::string message;
};

struct ExecutiveSegmentedView {  // after each segmentation, BEFORE the rover moves again
  std::uint32_t step = 0;
  const Segmentation* segmentation = nullptr;  // the C++ result SegmentBehavior uses
  proto::SegmentResult result;                 // its wire form with interest (no stage images)
  Pose2 estimate;                              // when the image was taken
};

struct ExecutiveHooks {  // all optional; the server leaves them empty
  std::function<void(const proto::ExecutiveStepRecord&)> on_step;
  std::function<void(const ExecutiveSegmentedView&)> on_segmented;
  std::function<void(const ExecutiveSampleAttempt&)> on_attempt;
  NavigationStepObserver on_drive_step;  // each drive step's NavigationStepRecord (collisions etc.)
};

// The running executive's status, for telemetry and `autonomy status` from the server's threads
// while the command thread runs the cycle. Thread-safe.
class ExecutiveStatusBoard {
 public:
  void Set(const proto::AutonomyStatus& status) {
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = status;
    ++version_;
  }
  proto::AutonomyStatus Get() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return status_;
  }
  // Changes with every Set: telemetry sends the status only when it changed.
  std::uint64_t version() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return version_;
  }

 private:
  mutable std::mutex mutex_;
  proto::AutonomyStatus status_;
  std::uint64_t version_ = 0;
};

struct ExecutiveSetup {
  NavigationSetup navigation;       // planner options, services, limits
  ArmServices* arm = nullptr;       // null: no sample module possible
  proto::ExecutiveOptions options;  // validated
  ExecutiveHooks hooks;
  ExecutiveStatusBoard* board = nullptr;  // null: nobody reads the status while it runs
};

// The autonomy_start command. Runs cycles until a stop condition: the step count, the time, the
// cache full (acquisition), the goal reached, a fault (a safe stop with the reason), or a stop.
// The final ack carries the AutonomyStatus: COMPLETED for the step count, the time, the cache
// full and the goal; FAILED with the safety monitor's reason for a fault; CANCELLED for a stop.
class ExecutiveBehavior : public Behavior {
 public:
  ExecutiveBehavior(proto::AutonomyStart request /* defaults resolved */, ExecutiveSetup setup);
  std::string Name() const override { return "autonomy_start"; }
  Outcome Run(BehaviorContext& context) override;  // final ack carries AutonomyStatus
  bool Autonomous() const override { return true; }

  // The status as the run left it (also after Run returns).
  const proto::AutonomyStatus& status() const { return status_; }

 private:
  class Cycle;
  proto::AutonomyStart request_;
  ExecutiveSetup setup_;
  proto::AutonomyStatus status_;
};

// The built-in defaults (deploy/config/executive.textproto states them) and their check.
proto::ExecutiveOptions DefaultExecutiveOptions();
Status ValidateExecutiveOptions(const proto::ExecutiveOptions& options);
// `overrides` (RoverConfig.executive) merged over the defaults.
proto::ExecutiveOptions ResolveExecutiveOptions(const proto::ExecutiveOptions& overrides);

// Validates an autonomy_start at the boundary and resolves its defaults (the module, the step
// count, the tolerance, the interest threshold and beta): a non-finite or out-of-range argument,
// a goal outside the yard or inside an operator obstacle, a sample module without an arm, is
// rejected with its reason before anything moves.
BehaviorOrRejection MakeExecutiveBehavior(const proto::Command& command, const ExecutiveSetup& setup,
                                          const proto::InterestOptions& interest);

// The name the CLI and the docs use for a module ("off", "acquire", "image", "abrade", "deploy").
std::string SampleModuleName(proto::SampleModule module);

}  // namespace rover
