#pragma once

// The executive's sample stage (thesis 3.5, 3.7): segment the latest look, rate each sample's
// interest against the cache, and run the sample module on the most interesting one, approaching
// it first when it lies outside the arm's workspace. Internal to the executive.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "proto/autonomy.pb.h"
#include "proto/segmentation.pb.h"
#include "rover_server/behaviors/behavior.h"
#include "rover_server/behaviors/executive.h"

namespace rover {

// What the run remembers of samples by their world position, so a sample is not tried twice, nor
// counted twice as left.
struct SampleMemory {
  std::vector<Eigen::Vector2d> tried;       // attempted or given up on: not tried again
  std::vector<Eigen::Vector2d> approached;  // approached once already
  std::vector<Eigen::Vector2d> left;        // seen below the threshold
};

struct SampleStageResult {
  std::optional<Outcome> stop;  // a fault or a stop ends the run
  bool rover_moved = false;     // an approach or a deployment moved the rover: look again before driving
  std::uint32_t blobs = 0, interesting = 0;
  double best_interest = 0.0;
  double compute_ms = 0.0;  // segmentation and interest (the arm's motion and the approach excluded)
  std::string seen, decided, done;
};

struct SampleStageContext {
  const ExecutiveSetup* setup = nullptr;
  proto::SampleModule module = proto::SAMPLE_MODULE_ACQUIRE;
  proto::InterestOptions interest;  // the run's threshold and beta
  std::uint32_t step = 0;
  std::function<void(proto::ExecutiveStage)> set_stage;
  NavigationStepObserver on_approach_step;  // each approach drive step
};

SampleStageResult RunSampleStage(BehaviorContext& context, const SampleStageContext& stage, SampleMemory* memory,
                                 proto::AutonomyStatus* status);

// True when no sample of the smallest size the yard has would fit in the cache any more.
bool CacheFull(const ArmServices& arm);

}  // namespace rover
