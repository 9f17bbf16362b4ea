#include "rover_server/lab/localization_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>

#include <Eigen/Eigenvalues>

#include "common/options/options_loader.h"
#include "proto/world.pb.h"
#include "rover_server/behaviors/drive_behaviors.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/lab/localization_plots.h"
#include "rover_server/sim/sim_rover.h"

namespace rover {
namespace {

struct TrialSpec {
  const char* name;
  const char* world_file;  // relative to the deploy folder
  bool goal;               // drive to the world's first goal; else roam
};

constexpr TrialSpec kTrials[] = {
    {"reactive", "worlds/roaming_yard.textproto", false},
    {"unobstructed", "worlds/unobstructed_goal.textproto", true},
    {"obstructed", "worlds/obstructed_goal.textproto", true},
};

// The route: the thesis's bang-bang moves chosen by a driver that sees the real rocks (the
// simulator's truth), so the route does not depend on the estimate it grades. Reactive roaming
// wanders as thesis 4.4 did (rover_server/sim/roaming_eval.cc's rule); the goal trials turn
// towards the goal within 5 degrees and go round what blocks the way.
class RouteDriver {
 public:
  RouteDriver(const SimDrive& drive, std::uint64_t seed, bool goal, Eigen::Vector2d goal_xy)
      : drive_(drive), rng_(seed ^ 0x10ca112a710full), goal_(goal), goal_xy_(goal_xy) {}

  // 'F', 'B', 'L' or 'R' for the next move from the true pose.
  char Next(const Pose2& truth, bool last_move_blocked) {
    if (last_move_blocked) {
      return last_ == 'F' ? (last_ = 'B') : (last_ = direction_);
    }
    if (bout_turns_ > 0) {
      --bout_turns_;
      return last_ = direction_;
    }
    if (drive_.ObstacleAhead(truth, kLookaheadM, kSideMarginM)) {
      if (!avoiding_) {
        const int left = TurnsToClear(truth, +1.0), right = TurnsToClear(truth, -1.0);
        const bool pick_right = left == right ? Uniform() < 0.65 : right < left;
        direction_ = pick_right ? 'R' : 'L';
      }
      avoiding_ = true;
      clear_forwards_ = 3;
      return last_ = direction_;
    }
    avoiding_ = false;
    if (goal_) {
      const double bearing = WrapAngleRad(std::atan2(goal_xy_.y() - truth.y_m, goal_xy_.x() - truth.x_m) - truth.yaw_rad);
      if (clear_forwards_ > 0) {
        --clear_forwards_;
        return last_ = 'F';
      }
      if (std::abs(bearing) > DegToRad(5.0)) return last_ = (bearing > 0 ? 'L' : 'R');
      return last_ = 'F';
    }
    if (Uniform() < 0.03) {
      direction_ = Uniform() < 0.65 ? 'R' : 'L';
      bout_turns_ = static_cast<int>(Uniform() * 3.0);
      return last_ = direction_;
    }
    return last_ = 'F';
  }

 private:
  static constexpr double kLookaheadM = 0.5;
  static constexpr double kSideMarginM = 0.17;  // room to turn in place beside a rock

  double Uniform() { return std::uniform_real_distribution<double>(0.0, 1.0)(rng_); }
  int TurnsToClear(const Pose2& from, double sign) const {
    for (int k = 1; k <= 18; ++k) {
      if (!drive_.ObstacleAhead({from.x_m, from.y_m, from.yaw_rad + sign * k * DegToRad(10.0)}, kLookaheadM,
                                kSideMarginM)) {
        return k;
      }
    }
    return 99;
  }

  const SimDrive& drive_;
  std::mt19937_64 rng_;
  bool goal_;
  Eigen::Vector2d goal_xy_;
  char last_ = 'F', direction_ = 'R';
  bool avoiding_ = false;
  int bout_turns_ = 0, clear_forwards_ = 0;
};

double HeadingErrorDeg(const Pose2& a, const Pose2& b) { return RadToDeg(std::abs(WrapAngleRad(a.yaw_rad - b.yaw_rad))); }
double PositionError(const Pose2& a, const Pose2& b) { return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m); }

PoseErrorStats Summarize(const std::vector<LocalizationStep>& steps, bool ekf) {
  PoseErrorStats s;
  if (steps.empty()) return s;
  for (const LocalizationStep& step : steps) {
    const double e = ekf ? step.ekf_error_m : step.dr_error_m;
    s.mean_m += e;
    s.max_m = std::max(s.max_m, e);
    s.heading_mean_deg += ekf ? step.ekf_heading_error_deg : step.dr_heading_error_deg;
  }
  s.mean_m /= steps.size();
  s.heading_mean_deg /= steps.size();
  s.final_m = ekf ? steps.back().ekf_error_m : steps.back().dr_error_m;
  return s;
}

}  // namespace

std::vector<std::string> LocalizationTrials() {
  std::vector<std::string> names;
  for (const TrialSpec& t : kTrials) names.push_back(t.name);
  return names;
}

StatusOr<LocalizationEvalResult> RunLocalizationTrial(const LocalizationEvalOptions& options) {
  const TrialSpec* spec = nullptr;
  for (const TrialSpec& t : kTrials) {
    if (options.trial == t.name) spec = &t;
  }
  if (!spec) return Status::Error("unknown trial '" + options.trial + "': use reactive, unobstructed or obstructed");

  // The trial's yard with its own fill for the seed.
  proto::World world_spec;
  const std::string world_path = (std::filesystem::path(options.deploy_dir) / spec->world_file).string();
  if (Status s = MergeTextProtoFile(world_path, &world_spec); !s.ok()) return s;
  if (world_spec.has_random()) world_spec.mutable_random()->set_seed(world_spec.random().seed() + 7919 * options.seed);
  StatusOr<SimWorld> world = SimWorld::FromProto(world_spec);
  if (!world.ok()) return Status::Error(world_path + ": " + world.status().message());
  Eigen::Vector2d goal_xy(0, 0);
  if (spec->goal) {
    if (world->spec().goals().empty()) return Status::Error(world_path + " has no goal");
    goal_xy = {world->spec().goals(0).x_m(), world->spec().goals(0).y_m()};
  }

  proto::RoverConfig config = options.config;
  config.mutable_sim()->set_seed(options.seed);
  config.mutable_sim()->set_ideal_drive(false);
  config.mutable_sim()->set_real_time_factor(0.0);
  config.mutable_perception()->set_look_after_motion(false);  // the loop below looks after each move
  auto rover = SimRover::Create(config, std::move(world).value(), world_path);
  if (!rover.ok()) return rover.status();
  auto* sim_drive = dynamic_cast<SimDrive*>(&(*rover)->drive());
  if (!sim_drive) return Status::Error("the localization trials need the slipping drive");
  auto perception = PerceptionService::Create(config.perception(), options.deploy_dir);
  if (!perception.ok()) return perception.status();
  RoverStateStore state((*rover)->start_pose(), config.estimation());

  BehaviorContext context;
  context.hardware = &(*rover)->hardware();
  context.state = &state;
  context.perception = perception->get();
  context.report_progress = [](double) {};
  context.cancelled = [] { return false; };

  LocalizationEvalResult result;
  result.trial = spec->name;
  result.seed = options.seed;
  std::vector<Pose2> truth_track{(*rover)->start_pose()}, ekf_track{(*rover)->start_pose()},
      dr_track{(*rover)->start_pose()};
  std::vector<double> stamps{0.0};
  std::vector<Eigen::Matrix3d> covariances{Eigen::Matrix3d::Zero()};
  auto look = [&]() -> StatusOr<double> {
    auto looked = (*perception)->Look(*context.hardware, state, nullptr);
    if (!looked.ok()) return looked.status();
    return looked->map->times.total_ms + looked->registration_map_ms + looked->feature_tracking_ms +
           looked->registration.time_ms;
  };
  if (auto first = look(); !first.ok()) return first.status();

  RouteDriver driver(*sim_drive, options.seed, spec->goal, goal_xy);
  const int max_moves = options.max_iterations > 0 ? options.max_iterations : (spec->goal ? 200 : 140);
  const int forwards_wanted = spec->goal || options.max_iterations > 0 ? max_moves : 48;
  proto::DriveOptions drive_options = config.drive();
  bool blocked = false;
  Pose2 truth = (*rover)->start_pose();
  std::vector<double> cycle_ms;
  // ROVER_EVAL_DEBUG=1: a line a move on stderr (truth, errors, what the registration came to).
  const bool debug = std::getenv("ROVER_EVAL_DEBUG") != nullptr;
  for (int move = 0; move < max_moves && result.forwards < forwards_wanted; ++move) {
    if (spec->goal && PositionError(truth, {goal_xy.x(), goal_xy.y(), 0}) < 0.3) {
      result.reached_goal = true;
      break;
    }
    const char action = driver.Next(truth, blocked);
    Outcome outcome;
    if (action == 'F' || action == 'B') {
      DriveDistanceBehavior behavior(action == 'F' ? drive_options.increment_m() : -drive_options.increment_m(),
                                     drive_options);
      outcome = behavior.Run(context);
      (action == 'F' ? result.forwards : result.backups) += 1;
    } else {
      RotateBehavior behavior(action == 'L' ? drive_options.increment_deg() : -drive_options.increment_deg(),
                              drive_options);
      outcome = behavior.Run(context);
      (action == 'L' ? result.left_turns : result.right_turns) += 1;
    }
    blocked = outcome.reason == proto::REASON_COLLISION;
    result.collisions += blocked ? 1 : 0;
    StatusOr<double> ms = look();
    if (!ms.ok()) return ms.status();
    cycle_ms.push_back(*ms);

    const Pose2 now = *sim_drive->TruePose();
    result.distance_m += PositionError(now, truth);
    truth = now;
    const RoverStateSnapshot snapshot = state.Snapshot();
    LocalizationStep step;
    step.action = action;
    step.truth = truth;
    step.ekf = snapshot.T_world_rover;
    step.dead_reckoned = snapshot.dead_reckoned;
    step.ekf_error_m = PositionError(step.ekf, truth);
    step.dr_error_m = PositionError(step.dead_reckoned, truth);
    step.ekf_heading_error_deg = HeadingErrorDeg(step.ekf, truth);
    step.dr_heading_error_deg = HeadingErrorDeg(step.dead_reckoned, truth);
    step.fused = snapshot.registration.fused;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(snapshot.covariance.topLeftCorner<2, 2>());
    step.sigma_m = std::sqrt(std::max(0.0, eigen.eigenvalues()(1)));
    step.cycle_ms = *ms;
    result.steps.push_back(step);
    if (debug) {
      std::fprintf(stderr, "%3d %c truth %.3f,%.3f,%.1f  ekf err %.3f  dr err %.3f  %s\n", move, action, truth.x_m,
                   truth.y_m, RadToDeg(truth.yaw_rad), step.ekf_error_m, step.dr_error_m,
                   snapshot.registration.summary.c_str());
    }
    truth_track.push_back(step.truth);
    ekf_track.push_back(step.ekf);
    dr_track.push_back(step.dead_reckoned);
    stamps.push_back((*rover)->clock().NowS());
    covariances.push_back(snapshot.covariance);
  }
  if (spec->goal && PositionError(truth, {goal_xy.x(), goal_xy.y(), 0}) < 0.3) result.reached_goal = true;
  result.iterations = static_cast<int>(result.steps.size());
  result.turns = result.left_turns + result.right_turns;
  const RoverStateSnapshot final_state = state.Snapshot();
  result.accepted = final_state.registrations_accepted;
  result.refused = final_state.registrations_refused;
  result.ekf = Summarize(result.steps, true);
  result.dead_reckoning = Summarize(result.steps, false);
  if (!cycle_ms.empty()) {
    std::nth_element(cycle_ms.begin(), cycle_ms.begin() + cycle_ms.size() / 2, cycle_ms.end());
    result.cycle_ms_median = cycle_ms[cycle_ms.size() / 2];
  }

  if (!options.out_dir.empty()) {
    std::filesystem::create_directories(options.out_dir);
    const std::filesystem::path out(options.out_dir);
    for (const auto& [name, track] : {std::pair{"truth.tum", &truth_track}, std::pair{"ekf.tum", &ekf_track},
                                      std::pair{"dead_reckoning.tum", &dr_track}}) {
      if (Status s = WriteTumTrajectory((out / name).string(), stamps, *track); !s.ok()) return s;
    }
    LocalizationPlot plot;
    plot.title = std::string(spec->name) + " trial, seed " + std::to_string(options.seed);
    plot.truth = truth_track;
    plot.ekf = ekf_track;
    plot.dead_reckoned = dr_track;
    plot.covariances = covariances;
    if (spec->goal) plot.goal_xy = goal_xy;
    if (Status s = WriteTrackOverSky((*rover)->sky(), (*rover)->world(), plot, (out / "tracks.png").string()); !s.ok()) {
      return s;
    }
    std::vector<double> ekf_err, dr_err;
    for (const LocalizationStep& step : result.steps) {
      ekf_err.push_back(step.ekf_error_m);
      dr_err.push_back(step.dr_error_m);
    }
    if (Status s = WriteErrorPlot(plot.title, ekf_err, dr_err, (out / "error.png").string()); !s.ok()) return s;
  }
  return result;
}

}  // namespace rover
