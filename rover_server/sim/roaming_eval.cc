#include "rover_server/sim/roaming_eval.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "rover_server/sim/sim_clock.h"
#include "rover_server/sim/sim_drive.h"

namespace rover {

RoamingRunResult RunRoaming(const SimWorld& world, proto::SimDriveOptions drive_options,
                            std::uint64_t seed, const RoamingRunOptions& run) {
  drive_options.set_seed(seed);
  SimClock clock(0.0);
  SimDrive drive(&world, &clock, drive_options);
  std::mt19937_64 rng(seed ^ 0x5ca1ab1e0ddba11ull);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);

  const double forward_s = run.forward_step_m / drive.NominalSpeedMPerS();
  const double turn_s = DegToRad(run.turn_step_deg) / drive.NominalTurnRateRadPerS();
  const double turn_rad = DegToRad(run.turn_step_deg);

  RoamingRunResult out;
  const Pose2 start = *drive.TruePose();
  Pose2 dead_reckoned = start;
  Pose2 truth = start;
  int bout_turns = 0;
  TurnDirection bout_direction = TurnDirection::kRight;
  bool avoiding = false;
  bool last_turn_blocked = false;
  out.true_track.push_back(start);
  out.dead_reckoned_track.push_back(start);
  // How many turn increments towards `direction` until the way ahead is clear (big if never).
  auto turns_to_clear = [&](const Pose2& from, double direction) {
    for (int k = 1; k <= 18; ++k) {
      const Pose2 p{from.x_m, from.y_m, from.yaw_rad + direction * k * turn_rad};
      if (!drive.ObstacleAhead(p, run.lookahead_m, run.side_margin_m)) return k;
    }
    return 99;
  };
  for (int move = 0; move < run.max_moves && out.forwards < run.forward_moves; ++move) {
    // Decide from the truth, as a working obstacle detector would see the real rocks.
    enum class Action { kForward, kTurn, kBackUp } action = Action::kForward;
    if (last_turn_blocked) {
      // A turn met a rock or the wall: back away from it, then carry on turning.
      action = Action::kBackUp;
      last_turn_blocked = false;
    } else if (bout_turns > 0) {
      action = Action::kTurn;
      --bout_turns;
    } else if (drive.ObstacleAhead(truth, run.lookahead_m, run.side_margin_m)) {
      action = Action::kTurn;
      if (!avoiding) {
        const int left = turns_to_clear(truth, +1.0), right = turns_to_clear(truth, -1.0);
        const bool pick_right =
            left == right ? uniform(rng) < run.right_turn_fraction : right < left;
        bout_direction = pick_right ? TurnDirection::kRight : TurnDirection::kLeft;
      }
      avoiding = true;
    } else {
      avoiding = false;
      if (uniform(rng) < run.wander_turn_probability) {
        action = Action::kTurn;
        bout_direction = uniform(rng) < run.right_turn_fraction ? TurnDirection::kRight
                                                                : TurnDirection::kLeft;
        bout_turns = static_cast<int>(uniform(rng) * 3.0);  // 0-2 more after this one
      }
    }

    DriveResult r;
    if (action == Action::kTurn) {
      r = drive.TurnInPlace(turn_s, bout_direction);
      (bout_direction == TurnDirection::kLeft ? out.left_turns : out.right_turns) += 1;
      dead_reckoned.yaw_rad = WrapAngleRad(dead_reckoned.yaw_rad + r.rotation_rad);
      last_turn_blocked = r.collided;
    } else {
      r = action == Action::kForward ? drive.Forward(forward_s) : drive.Backward(forward_s);
      (action == Action::kForward ? out.forwards : out.backups) += 1;
      dead_reckoned = dead_reckoned.Compose({r.distance_m, 0.0, 0.0});
      out.commanded_path_m += std::abs(r.distance_m);
    }
    if (r.collided) ++out.collisions;
    const Pose2 now = *drive.TruePose();
    out.true_path_m += std::hypot(now.x_m - truth.x_m, now.y_m - truth.y_m);
    truth = now;
    out.true_track.push_back(truth);
    out.dead_reckoned_track.push_back(dead_reckoned);
    out.error_m.push_back(std::hypot(dead_reckoned.x_m - truth.x_m, dead_reckoned.y_m - truth.y_m));
  }
  out.net_displacement_m = std::hypot(truth.x_m - start.x_m, truth.y_m - start.y_m);
  for (double e : out.error_m) {
    out.mean_error_m += e;
    out.max_error_m = std::max(out.max_error_m, e);
  }
  if (!out.error_m.empty()) {
    out.mean_error_m /= static_cast<double>(out.error_m.size());
    out.final_error_m = out.error_m.back();
  }
  const SimDriveStats stats = drive.stats();
  out.rock_climbs = stats.rock_climbs;
  out.snags = stats.snags;
  return out;
}

RoamingSummary Summarize(const std::vector<RoamingRunResult>& runs) {
  RoamingSummary s;
  s.runs = static_cast<int>(runs.size());
  if (runs.empty()) return s;
  for (const auto& r : runs) {
    s.mean_of_mean_error_m += r.mean_error_m;
    s.mean_of_max_error_m += r.max_error_m;
    s.max_of_max_error_m = std::max(s.max_of_max_error_m, r.max_error_m);
    s.mean_final_error_m += r.final_error_m;
    s.mean_forwards += r.forwards;
    s.mean_turns += r.left_turns + r.right_turns;
    s.mean_collisions += r.collisions;
    s.mean_true_path_m += r.true_path_m;
    s.mean_net_displacement_m += r.net_displacement_m;
    s.mean_rock_climbs += r.rock_climbs;
    s.mean_snags += r.snags;
  }
  const double n = static_cast<double>(runs.size());
  for (double* v : {&s.mean_of_mean_error_m, &s.mean_of_max_error_m, &s.mean_final_error_m,
                    &s.mean_forwards, &s.mean_turns, &s.mean_collisions, &s.mean_true_path_m,
                    &s.mean_net_displacement_m, &s.mean_rock_climbs, &s.mean_snags}) {
    *v /= n;
  }
  return s;
}

}  // namespace rover
