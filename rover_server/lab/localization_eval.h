#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/options.pb.h"

namespace rover {

// The thesis's localization trials (4.4-4.5, table 4.1) driven in the simulated yard through the
// server's own code path: each move runs the drive behaviors, each look the perception service,
// whose terrain map the state store's estimator registers and fuses. The simulator's truth only
// chooses the route (a seeded driver that sees the real rocks, until navigation drives) and grades.
struct LocalizationEvalOptions {
  std::string trial = "reactive";  // reactive | unobstructed | obstructed
  std::uint64_t seed = 1;          // the yard's fill, the drive's slip, the cameras' noise, the route
  int max_iterations = 0;          // 0: the trial's own (reactive: 48 forwards; goals: 200 moves)
  proto::RoverConfig config;       // the rover's configuration; the trial sets world and seed
  std::string deploy_dir;          // resolves the config's relative files
  std::string out_dir;             // when set: TUM trajectories and plots
};

struct LocalizationStep {
  char action = 'F';               // F forward, B back, L left, R right
  Pose2 truth, ekf, dead_reckoned;
  double ekf_error_m = 0.0, dr_error_m = 0.0;
  double ekf_heading_error_deg = 0.0, dr_heading_error_deg = 0.0;
  bool fused = false;
  double sigma_m = 0.0;            // sqrt of the largest eigenvalue of the position covariance
  double cycle_ms = 0.0;           // terrain map + registration + filter (the look, rendering excluded)
};

struct PoseErrorStats {
  double mean_m = 0.0, max_m = 0.0, final_m = 0.0, heading_mean_deg = 0.0;
};

struct LocalizationEvalResult {
  std::string trial;
  std::uint64_t seed = 0;
  double distance_m = 0.0;         // true path length
  int iterations = 0, forwards = 0, turns = 0, left_turns = 0, right_turns = 0, backups = 0;
  int collisions = 0;
  int accepted = 0, refused = 0;   // registrations fused, and refused or gated
  bool reached_goal = false;       // goal trials: the true position within 0.3 m of the goal
  PoseErrorStats ekf, dead_reckoning;
  double cycle_ms_median = 0.0;
  std::vector<LocalizationStep> steps;
};

StatusOr<LocalizationEvalResult> RunLocalizationTrial(const LocalizationEvalOptions& options);

// The trials' names, for --help and validation.
std::vector<std::string> LocalizationTrials();

}  // namespace rover
