#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/segmentation.pb.h"
#include "proto/world.pb.h"
#include "rover_server/lab/navigation_eval.h"
#include "rover_server/lab/segmentation_eval.h"

namespace rover {

// Thesis 4.6: the rover released in a sample field runs its cycle (terrain map -> sample
// segmentation and acquisition -> obstacle avoidance) for N steps. The simulator's truth only
// grades: every segmented image against the rocks the camera really saw (table 4.2), the contacts
// the drive reports and wheels over pits, the rocks that really went into the cache.
struct RoamingAcquisitionOptions {
  NavigationEvalOptions base;  // the rover's configuration, deploy dir, verbose
  std::uint32_t steps = 172;   // section 4.6's run
  // Table 4.2's grading: border_m, correct_error_m and questionable_error_m as eval segmentation.
  SegmentationEvalOptions grading;
  std::string out_dir;         // when set: the track over the sky image, the step log, overlays
};

// One sample-module routine the cycle started.
struct AcquisitionAttempt {
  std::uint32_t step = 0;
  Eigen::Vector3d target_world = Eigen::Vector3d::Zero();  // where the rover believed the sample was
  // The same point in the rover's frame placed by the true pose instead: where it really was.
  Eigen::Vector2d target_true_xy = Eigen::Vector2d::Zero();
  double interest = 0.0;
  bool success = false;
  std::string reason;   // the routine's reason name when it failed
  std::string message;
};

// The cache's record against eq. 3.27: a sample deposited while the cache was a fraction f full was
// worth taking only if its signature lay at least threshold * expected_difference * exp(beta f)
// from every sample already in it. Every deposit closer than that to an earlier one is a violation.
struct CacheCheck {
  int samples = 0;
  int violations = 0;
  double min_distance = 0.0;         // the closest pair of signatures (0 with fewer than 2 samples)
  double min_margin = 0.0;           // the smallest distance / allowed over deposits after the first
  std::string why;                   // each violation, for people
};
CacheCheck CheckCacheSignatures(const proto::SampleCacheRecord& record, const proto::InterestOptions& interest);

struct RoamingAcquisitionRun {
  std::uint64_t seed = 0;
  int steps = 0;
  int collisions = 0;        // contacts the drive reported plus steps ending with a wheel over a pit
  int faults = 0;            // runs that ended on a safety stop (0 or 1)
  std::string end;           // how the run ended (end cause, or the routine's reason)
  std::string end_message;
  int acquired = 0;          // samples put in the cache by this run (the rover's count)
  int acquired_true = 0;     // rocks that really went into the simulated cache and are samples
  int attempts = 0, successes = 0;
  int skipped_interesting = 0, left_uninteresting = 0;
  double cache_fill = 0.0;   // the rover's cache model, [0, 1]
  CacheCheck cache;
  SegmentationEvalResult table_4_2;  // every segmented image, graded
  double cycle_ms_median = 0.0;      // compute per cycle (rendering and arm motion excluded)
  double distance_m = 0.0;           // true path length
  // As eval roaming counts them: 36 steps in a row whose true position stays within 0.15 m of
  // where they began (the rover busy on the spot, seeing the same ground again).
  int oscillation_locks = 0;
  double estimate_max_m = 0.0, estimate_final_m = 0.0;  // the rover's position estimate against the truth
  std::vector<Pose2> truth, estimate;
  std::vector<AcquisitionAttempt> attempt_log;
  std::vector<std::string> step_log;  // a line a step
};

// A thesis fig. 4.13 yard drawn from the seed: deploy/worlds/sample_field.textproto (dense small
// sample rocks of several sizes and textures, sparse obstacles) with its random fill, the sun and
// the start heading drawn from the seed.
StatusOr<proto::World> MakeSampleFieldYard(const std::string& deploy_dir, std::uint64_t seed);

StatusOr<RoamingAcquisitionRun> RunRoamingAcquisition(const proto::World& world, const RoamingAcquisitionOptions& options,
                                                      std::uint64_t seed);

// Rates over seeds: table 4.2 summed over every image, attempts' success rate, collisions,
// faults and cache violations summed, the per-seed medians' median of the cycle time.
struct RoamingAcquisitionSummary {
  int runs = 0, steps = 0, collisions = 0, faults = 0, acquired = 0, acquired_true = 0, attempts = 0, successes = 0;
  int skipped_interesting = 0, cache_violations = 0, oscillation_locks = 0;
  double estimate_max_m = 0.0;     // the worst over the runs
  double success_rate = 0.0;       // successes / attempts (1 with no attempt)
  double mean_cache_fill = 0.0;
  double cycle_ms_median = 0.0;
  SegmentationEvalResult table_4_2;
};
RoamingAcquisitionSummary SummarizeRoamingAcquisition(const std::vector<RoamingAcquisitionRun>& runs);

// One JSON object (no newline): the keys plus the checks behind them.
std::string RoamingAcquisitionJson(const RoamingAcquisitionRun& run);
std::string RoamingAcquisitionSummaryJson(const RoamingAcquisitionSummary& summary);

}  // namespace rover
