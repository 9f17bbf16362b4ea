#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/camera/stereo_rig.h"
#include "common/status/status.h"
#include "proto/manipulation.pb.h"
#include "rover_server/hardware/stereo_camera.h"
#include "rover_server/lab/operator_stereo_locator.h"
#include "rover_server/lab/sim_rig_calibration.h"

namespace rover {

struct ArmEvalOptions {
  int trials = 200;
  std::uint64_t seed = 1;
  // Run only the trials t with t % shard_count == shard_index (--shard K/N: index K - 1); every
  // trial keeps its draw and seed, so the shards add up to the whole sweep.
  int shard_index = 0, shard_count = 1;
  std::vector<std::string> routines = {"acquire", "image", "abrade", "deploy", "trench"};
  proto::ManipulationOptions manipulation;  // resolved and validated
  // The arm's real mount differs from the design by up to this (mounting tolerance), so the
  // hand-eye calibration has something to find.
  double mount_tolerance_m = 0.005;
  double mount_tolerance_deg = 0.5;
  double fiducial_noise_px = 0.3;  // the end effector's fiducial as a detector finds it
  // Designate in the full-resolution pair (512 x 486) rather than the subsampled one: a 2 cm
  // pebble half a metre away is only ~3 pixels across at 256 x 243.
  bool full_resolution = true;
  // Draws of a trial before the evaluation stops screening it for a reachable sample and runs the
  // last one anyway (counted in RoutineEvalStats::unscreened_draws). 0: run the first unscreened.
  int max_draws = 200;
  std::function<void(const std::string&)> log;  // progress lines (stderr), may be empty
};

struct RoutineEvalStats {
  int trials = 0;
  int successes = 0;
  double total_duration_s = 0.0;  // over the successful trials
  std::map<std::string, int> failures;  // why, counted
  // Trials for which no draw in max_draws passed the reachability screen: run on the last draw anyway,
  // and counted here so an unreachable trial's failure is not mistaken for the routine's.
  int unscreened_draws = 0;
  double success_rate() const { return trials ? static_cast<double>(successes) / trials : 0.0; }
  double mean_duration_s() const { return successes ? total_duration_s / successes : 0.0; }
};

struct ArmEvalReport {
  std::map<std::string, RoutineEvalStats> routines;
  // Trench: excavated volume (the simulator's) per minute of routine time, adaptive and the fixed
  // pattern on the same trials, and each one's peak link strain.
  double trench_adaptive_m3_per_min = 0.0, trench_fixed_m3_per_min = 0.0;
  double trench_volume_ratio_vs_fixed = 0.0;
  // The same over the digging alone (the passes, and the adaptive pattern's scratch), leaving out
  // what both patterns spend alike: swinging out from stow and back, finding the surface.
  double trench_digging_ratio_vs_fixed = 0.0;
  double trench_adaptive_peak_microstrain = 0.0, trench_fixed_peak_microstrain = 0.0;
  int trench_fixed_successes = 0, trench_fixed_trials = 0;
  double trench_fixed_bite_m = 0.0;  // the fixed pattern's bite at equal peak strain
  // Calibration and location quality.
  double stereo_calibration_rms_px = 0.0;
  int stereo_calibration_views = 0;
  double hand_eye_rms_m = 0.0;
  double hand_eye_error_m = 0.0;    // calibrated T_rover_arm0's origin against the truth
  double hand_eye_error_deg = 0.0;
  int hand_eye_poses = 0;
  double locate_error_median_m = 0.0;  // located point to the true visible surface point
  double locate_error_p95_m = 0.0;
  int locate_failures = 0;
  int trials_per_routine = 0;
  int max_draws = 0;
  std::uint64_t seed = 0;
};

// Runs every routine on `trials` random reachable samples and soils in the simulated yard, each
// target located through the cameras (OperatorStereoLocator) after the rig and the hand-eye
// transform were calibrated, and checks each result against the simulator's truth.
StatusOr<ArmEvalReport> RunArmEval(const ArmEvalOptions& options);

std::string ArmEvalJson(const ArmEvalReport& report);
std::string ArmEvalText(const ArmEvalReport& report);

}  // namespace rover
