#pragma once

#include <cstdint>
#include <vector>

#include "common/geometry/pose2.h"
#include "proto/sim_physics.pb.h"
#include "rover_server/sim/world.h"

namespace rover {

// A thesis-4.4-like reactive roaming run, used to tune and check the drive's error model: how far
// dead reckoning (integrated DriveResult odometry, thesis 3.3.3) drifts from the truth.
struct RoamingRunOptions {
  int forward_moves = 48;       // thesis 4.4: 48 forwards, 20 right and 11 left turns
  int max_moves = 140;          // ends the run even if walls keep it turning
  double forward_step_m = 0.20; // bang-bang increments
  double turn_step_deg = 10.0;
  // The avoidance: a perfect detector (SimDrive::ObstacleAhead) looks this far ahead; the rover
  // turns away until the way is clear, towards the side that is clear sooner. A turn that meets
  // a rock is followed by one increment backwards.
  double lookahead_m = 0.5;
  // The corridor is widened by this each side so that the rover passes rocks far enough off to
  // turn in place beside them (its wheels sweep a 0.39 m circle).
  double side_margin_m = 0.17;
  // With the way clear, the rover still turns now and then, as the thesis's wandering did: a bout
  // of 1-3 turns with this probability per move, to the right with right_turn_fraction.
  double wander_turn_probability = 0.03;
  double right_turn_fraction = 0.65;
};

struct RoamingRunResult {
  int forwards = 0, left_turns = 0, right_turns = 0, backups = 0, collisions = 0;
  int rock_climbs = 0, snags = 0;
  double commanded_path_m = 0.0;  // sum of odometric |distance|
  double true_path_m = 0.0;       // length of the true track
  double net_displacement_m = 0.0;
  std::vector<double> error_m;    // |dead-reckoned - true position| after each move
  std::vector<Pose2> true_track, dead_reckoned_track;  // after each move, start first
  double mean_error_m = 0.0, max_error_m = 0.0, final_error_m = 0.0;
};

struct RoamingSummary {
  int runs = 0;
  double mean_of_mean_error_m = 0.0;  // the thesis's "mean" column, averaged over runs
  double mean_of_max_error_m = 0.0;   // its "max" column, averaged over runs
  double max_of_max_error_m = 0.0;
  double mean_final_error_m = 0.0;
  double mean_forwards = 0.0, mean_turns = 0.0, mean_collisions = 0.0;
  double mean_true_path_m = 0.0, mean_net_displacement_m = 0.0;
  double mean_rock_climbs = 0.0, mean_snags = 0.0;
};

// Runs one roaming run on a private copy of the world's drive, seeded `seed` (drive noise and the
// wandering both), starting at the world's start pose. Deterministic.
RoamingRunResult RunRoaming(const SimWorld& world, proto::SimDriveOptions drive_options,
                            std::uint64_t seed, const RoamingRunOptions& run = {});
RoamingSummary Summarize(const std::vector<RoamingRunResult>& runs);

}  // namespace rover
