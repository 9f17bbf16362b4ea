#include "rover_server/lab/navigation_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>

#include <Eigen/Eigenvalues>

#include "rover_server/behaviors/navigation_behaviors.h"
#include "rover_server/behaviors/navigation_services.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/lab/astar_reference.h"
#include "rover_server/lab/localization_plots.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/sim/sim_drive.h"
#include "rover_server/sim/sim_rover.h"

namespace rover {
namespace {

// The goal's clearance from a rock's footprint: the rover's radius (0.39 m, half the diagonal of
// its 0.46 x 0.63 m frame), the flow navigator's clearance (0.05 m) and the map outline's 2.5 cm
// padding with a few centimetres of the estimate's smear.
constexpr double kGoalClearanceM = 0.39 + 0.05 + 0.08;
constexpr double kWheelRadiusM = 0.065;

double Uniform(std::mt19937_64& rng, double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); }

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Distance from p to the segment a-b.
double SegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

}  // namespace

// The planners' geometry: wheelbase = length - 2 wheel radii, track = frontal width - one wheel
// width of 0.06 m.
std::vector<Eigen::Vector2d> WheelPoints(const proto::PlanningRoverGeometry& g) {
  const double half_base = 0.5 * (g.length_m() - 2.0 * g.wheel_radius_m());
  const double half_track = 0.5 * (g.frontal_width_m() - 0.06);
  std::vector<Eigen::Vector2d> wheels;
  for (double x : {-half_base, 0.0, half_base}) {
    for (double y : {-half_track, half_track}) wheels.emplace_back(x, y);
  }
  return wheels;
}

bool WheelInPit(const SimWorld& world, const Pose2& pose, const std::vector<Eigen::Vector2d>& wheels) {
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  for (const Eigen::Vector2d& w : wheels) {
    const Eigen::Vector2d p(pose.x_m + c * w.x() - s * w.y(), pose.y_m + s * w.x() + c * w.y());
    for (const auto& pit : world.spec().pits()) {
      if (std::hypot(p.x() - pit.x_m(), p.y() - pit.y_m()) < pit.radius_m()) return true;
    }
  }
  return false;
}

namespace {

proto::PlanningOptions PlanningFor(const NavigationEvalOptions& options) {
  proto::PlanningOptions planning = options.config.has_planning() ? options.config.planning() : DefaultPlanningOptions();
  return planning;
}

}  // namespace

StatusOr<Loop> MakeLoop(const proto::World& world_spec, const NavigationEvalOptions& options, std::uint64_t seed) {
  StatusOr<SimWorld> world = SimWorld::FromProto(world_spec);
  if (!world.ok()) return Status::Error("world: " + world.status().message());
  proto::RoverConfig config = options.config;
  config.mutable_sim()->set_seed(seed);
  config.mutable_sim()->set_ideal_drive(false);  // SimDrive always: it reports the contacts
  if (options.ideal_drive) {
    // Exact odometry: no slip, drift, creep, kicks or snags; rocks still stop the rover.
    proto::SimDriveSlip* slip = config.mutable_sim_drive()->mutable_slip();
    for (auto set : {&proto::SimDriveSlip::set_forward_slip_at_softness_0, &proto::SimDriveSlip::set_forward_slip_at_softness_1,
                     &proto::SimDriveSlip::set_forward_slip_stddev, &proto::SimDriveSlip::set_side_slip_stddev,
                     &proto::SimDriveSlip::set_heading_drift_stddev_deg_per_m, &proto::SimDriveSlip::set_turn_slip_at_softness_0,
                     &proto::SimDriveSlip::set_turn_slip_at_softness_1, &proto::SimDriveSlip::set_turn_slip_stddev,
                     &proto::SimDriveSlip::set_turn_creep_stddev_m_per_s}) {
      (slip->*set)(0.0);
    }
    proto::SimDriveRocks* rocks = config.mutable_sim_drive()->mutable_rocks();
    rocks->set_climb_slowdown(0.0);
    rocks->set_climb_yaw_kick_stddev_deg(0.0);
    rocks->set_snag_probability(0.0);
  }
  config.mutable_sim()->set_real_time_factor(0.0);
  config.mutable_perception()->set_look_after_motion(false);  // the routines look at each step
  Loop loop;
  const std::string world_path = (std::filesystem::path(options.deploy_dir) / "worlds" / "generated").string();
  auto rover = SimRover::Create(config, std::move(world).value(), world_path);
  if (!rover.ok()) return rover.status();
  loop.rover = std::move(rover).value();
  loop.drive = dynamic_cast<SimDrive*>(&loop.rover->drive());
  if (!loop.drive) return Status::Error("the navigation evaluation needs the simulated drive (SimDrive)");
  auto perception = PerceptionService::Create(config.perception(), options.deploy_dir);
  if (!perception.ok()) return perception.status();
  loop.perception = std::move(perception).value();
  loop.state = std::make_unique<RoverStateStore>(loop.rover->start_pose(), config.estimation());
  const SimWorld& w = loop.rover->world();
  loop.services = std::make_unique<NavigationServices>(YardBounds{w.size_x_m(), w.size_y_m(), w.spec().name()});
  loop.context.hardware = &loop.rover->hardware();
  loop.context.state = loop.state.get();
  loop.context.perception = loop.perception.get();
  loop.context.report_progress = [](double) {};
  loop.context.cancelled = [] { return false; };
  return loop;
}

namespace {

void WriteRunFiles(const Loop& loop, const NavigationRun& run, const std::string& title, const std::string& out_dir) {
  std::filesystem::create_directories(out_dir);
  const std::filesystem::path out(out_dir);
  std::vector<double> stamps;
  for (std::size_t i = 0; i < run.truth.size(); ++i) stamps.push_back(static_cast<double>(i));
  (void)WriteTumTrajectory((out / "truth.tum").string(), stamps, run.truth);
  (void)WriteTumTrajectory((out / "estimate.tum").string(), stamps, run.estimate);
  LocalizationPlot plot;
  plot.title = title;
  plot.truth = run.truth;
  plot.ekf = run.estimate;
  plot.covariances = run.covariances;
  plot.goal_xy = run.goal;
  if (Status s = WriteTrackOverSky(loop.rover->sky(), loop.rover->world(), plot, (out / "tracks.png").string());
      !s.ok()) {
    std::fprintf(stderr, "plot: %s\n", s.message().c_str());
  }
  std::vector<double> ekf_err;
  for (std::size_t i = 0; i < run.truth.size(); ++i) {
    ekf_err.push_back(std::hypot(run.truth[i].x_m - run.estimate[i].x_m, run.truth[i].y_m - run.estimate[i].y_m));
  }
  (void)WriteErrorPlot(title, ekf_err, {}, (out / "error.png").string());
}

}  // namespace

proto::World MakeObstructedYard(std::uint64_t seed, double half_width_m) {
  for (std::uint64_t attempt = 0;; ++attempt) {
    std::mt19937_64 rng(seed * 1000003ull + attempt * 7919ull + 0x9a7e);
    proto::World w;
    w.set_name("obstructed_" + std::to_string(seed));
    w.set_description("random obstructed yard: large rocks across the straight line to the goal");
    w.set_size_x_m(6.0);
    w.set_size_y_m(6.0);
    w.mutable_relief()->set_amplitude_m(0.02);
    w.mutable_relief()->set_wavelength_m(3.0);
    w.set_base_softness(Uniform(rng, 0.2, 0.5));
    w.mutable_sun()->set_azimuth_deg(Uniform(rng, 0.0, 360.0));
    w.mutable_sun()->set_elevation_deg(Uniform(rng, 30.0, 60.0));
    // Start and goal 2.8-4 m apart, both well inside the yard.
    Eigen::Vector2d start, goal;
    do {
      start = {Uniform(rng, 0.8, 5.2), Uniform(rng, 0.8, 5.2)};
      goal = {Uniform(rng, 0.8, 5.2), Uniform(rng, 0.8, 5.2)};
    } while ((goal - start).norm() < 2.8 || (goal - start).norm() > 4.0);
    const Eigen::Vector2d dir = (goal - start).normalized();
    const double bearing = std::atan2(dir.y(), dir.x());
    w.set_start_x_m(start.x());
    w.set_start_y_m(start.y());
    // Facing roughly the goal, as an operator would leave it; +-40 degrees.
    w.set_start_yaw_deg(RadToDeg(bearing) + Uniform(rng, -40.0, 40.0));
    auto* g = w.add_goals();
    g->set_name("goal");
    g->set_x_m(goal.x());
    g->set_y_m(goal.y());
    // 1-3 large rocks on or near the line, between 35% and 65% of the way.
    const int blockers = 1 + static_cast<int>(Uniform(rng, 0.0, 3.0));
    const double along0 = Uniform(rng, 0.35, 0.65) * (goal - start).norm();
    const Eigen::Vector2d normal(-dir.y(), dir.x());
    double offset = -0.3 * (blockers - 1);
    for (int k = 0; k < blockers; ++k, offset += 0.6) {
      proto::Rock* r = w.add_rocks();
      const double a = Uniform(rng, 0.15, 0.28);
      const Eigen::Vector2d c = start + along0 * dir + (offset + Uniform(rng, -0.08, 0.08)) * normal;
      r->set_x_m(c.x());
      r->set_y_m(c.y());
      r->set_radius_x_m(a);
      r->set_radius_y_m(a * Uniform(rng, 0.75, 1.0));
      r->set_radius_z_m(Uniform(rng, 0.14, 0.2));
      r->set_embed_m(0.04);
      r->set_yaw_deg(Uniform(rng, 0.0, 180.0));
    }
    auto* fill = w.mutable_random();
    fill->set_seed(seed * 31 + attempt);
    fill->set_obstacle_rocks_per_m2(0.15);
    fill->set_obstacle_radius_min_m(0.04);
    fill->set_obstacle_radius_max_m(0.12);
    fill->set_sample_rocks_per_m2(0.3);
    fill->set_sample_size_min_m(0.02);
    fill->set_sample_size_max_m(0.06);
    fill->set_soil_patches(4);
    fill->set_keep_clear_radius_m(0.6);

    StatusOr<SimWorld> built = SimWorld::FromProto(w);
    if (!built.ok()) continue;
    const std::vector<ForbiddenDisc> hazards = TrueHazards(*built, half_width_m, 0.065);
    // Blocked: the straight line passes within a hazard's grown radius. Reachable: A* finds a way.
    bool blocked = false;
    for (const ForbiddenDisc& d : hazards) blocked |= SegmentDistance(d.center_m, start, goal) < d.radius_m;
    // The goal as a scientist would designate it: where the rover can stand and turn. Every rock
    // the rover's maps count as an obstacle (higher than half a wheel, not only those it cannot
    // climb) stays farther from it than the rover's radius, the navigator's clearance and the
    // map outline's padding; else the maps swallow the goal and the run measures the generator.
    bool goal_clear = true;
    for (const ForbiddenDisc& d : TrueHazards(*built, kGoalClearanceM, 0.5 * kWheelRadiusM)) {
      goal_clear &= (d.center_m - goal).norm() > d.radius_m;
    }
    if (!blocked || !goal_clear) continue;
    AStarOptions astar;
    astar.yard_margin_m = half_width_m;
    if (!AStarShortestPath(hazards, w.size_x_m(), w.size_y_m(), start, goal, astar)) continue;
    return w;
  }
}

proto::World MakeDenseRockField(std::uint64_t seed) {
  proto::World w;
  w.set_name("dense_rocks_" + std::to_string(seed));
  w.set_description("dense rock field for roaming");
  w.set_size_x_m(6.0);
  w.set_size_y_m(6.0);
  w.mutable_relief()->set_amplitude_m(0.03);
  w.mutable_relief()->set_wavelength_m(2.5);
  w.set_base_softness(0.35);
  w.mutable_sun()->set_azimuth_deg(140);
  w.mutable_sun()->set_elevation_deg(40);
  w.set_start_x_m(3.0);
  w.set_start_y_m(3.0);
  w.set_start_yaw_deg(static_cast<double>(seed % 360));
  auto* fill = w.mutable_random();
  fill->set_seed(5200 + seed);
  fill->set_obstacle_rocks_per_m2(0.9);
  fill->set_obstacle_radius_min_m(0.06);
  fill->set_obstacle_radius_max_m(0.2);
  fill->set_sample_rocks_per_m2(0.5);
  fill->set_sample_size_min_m(0.02);
  fill->set_sample_size_max_m(0.06);
  fill->set_soil_patches(5);
  fill->set_keep_clear_radius_m(0.6);
  return w;
}

StatusOr<NavigationRun> RunGotoTrial(const proto::World& world, const NavigationEvalOptions& options,
                                     std::uint64_t seed) {
  if (world.goals().empty()) return Status::Error("the world has no goal");
  auto made = MakeLoop(world, options, seed);
  if (!made.ok()) return made.status();
  Loop& loop = made.value();
  const proto::PlanningOptions planning = PlanningFor(options);
  const std::vector<Eigen::Vector2d> wheels = WheelPoints(planning.rover());
  const SimWorld& sim_world = loop.rover->world();

  NavigationRun run;
  run.seed = seed;
  run.goal = {world.goals(0).x_m(), world.goals(0).y_m()};
  const Pose2 start = *loop.drive->TruePose();
  run.straight_m = std::hypot(run.goal.x() - start.x_m, run.goal.y() - start.y_m);
  const double half_width = 0.5 * planning.rover().frontal_width_m();
  AStarOptions astar;
  astar.yard_margin_m = half_width;
  if (auto path = AStarShortestPath(TrueHazards(sim_world, half_width, planning.rover().wheel_radius_m()),
                                    sim_world.size_x_m(), sim_world.size_y_m(), {start.x_m, start.y_m}, run.goal,
                                    astar)) {
    run.astar_m = path->length_m;
  }
  run.truth.push_back(start);
  run.estimate.push_back(loop.state->Snapshot().T_world_rover);
  run.covariances.push_back(loop.state->Snapshot().covariance);

  std::vector<double> look_ms, decide_ms;
  if (options.verbose) {
    std::fprintf(stderr, "%s: start %.2f,%.2f,%.0f goal %.2f,%.2f, A* %.2f m\n", world.name().c_str(), start.x_m,
                 start.y_m, RadToDeg(start.yaw_rad), run.goal.x(), run.goal.y(), run.astar_m);
  }
  NavigationSetup setup;
  setup.planning = planning;
  setup.services = loop.services.get();
  setup.limits.obstacles_from_world_map = options.obstacles_from_world_map;
  setup.observer = [&](const NavigationStepRecord& r) {
    look_ms.push_back(r.look_ms);
    decide_ms.push_back(r.decide_ms);
    const Pose2 truth = *loop.drive->TruePose();
    run.path_m += std::hypot(truth.x_m - run.truth.back().x_m, truth.y_m - run.truth.back().y_m);
    run.truth.push_back(truth);
    run.estimate.push_back(r.estimate_after);
    run.covariances.push_back(loop.state->Snapshot().covariance);
    if (WheelInPit(sim_world, truth, wheels)) ++run.pit_entries;
    if (options.verbose) {
      std::fprintf(stderr, "%3u %-7s truth %.2f,%.2f,%.0f est %.2f,%.2f err %.2f obst %zu pts %zu/%d  %s\n", r.index,
                   ActionName(r.decision.action), truth.x_m, truth.y_m, RadToDeg(truth.yaw_rad), r.estimate_after.x_m,
                   r.estimate_after.y_m,
                   std::hypot(truth.x_m - r.estimate_after.x_m, truth.y_m - r.estimate_after.y_m), r.obstacles,
                   r.terrain_points, r.textured, r.decision.why.c_str());
      if (std::getenv("ROVER_EVAL_OBSTACLES")) {
        const proto::NavigationStatus status = loop.services->Status();
        for (const proto::NavObstacle& o : status.obstacles()) {
          std::fprintf(stderr, "      obstacle %u (%s) at %.2f,%.2f r %.2f (%.2f x %.2f)\n", o.id(),
                       o.source() == proto::OBSTACLE_SOURCE_MAP ? "map" : "operator", o.center().x_m(),
                       o.center().y_m(), o.radius_m(), o.semi_major_m(), o.semi_minor_m());
        }
      }
    }
  };
  proto::Command command;
  proto::GoTo* g = command.mutable_goto_();
  g->set_x_m(run.goal.x());
  g->set_y_m(run.goal.y());
  g->set_tolerance_m(options.tolerance_m);
  g->set_max_steps(options.max_steps);
  g->set_planner(options.planner);
  BehaviorOrRejection made_behavior = MakeNavigationBehavior(command, setup);
  const int collisions_before = loop.drive->stats().collisions;
  Outcome outcome;
  if (!made_behavior.behavior) {
    outcome = Outcome::Make(proto::ACK_REJECTED, made_behavior.reason, made_behavior.message);
  } else {
    outcome = made_behavior.behavior->Run(loop.context);
  }
  run.collisions = loop.drive->stats().collisions - collisions_before + run.pit_entries;
  const Pose2 final_truth = *loop.drive->TruePose();
  run.true_final_error_m = std::hypot(final_truth.x_m - run.goal.x(), final_truth.y_m - run.goal.y());
  run.success = run.true_final_error_m <= options.success_radius_m;
  run.completed = outcome.state == proto::ACK_COMPLETED;
  run.message = outcome.message;
  run.reason = run.completed ? (run.success ? "" : "ARRIVED_OFF_GOAL") : proto::Reason_Name(outcome.reason);
  if (outcome.has_navigation_result) {
    run.steps = static_cast<int>(outcome.navigation_result.steps());
    run.forwards = static_cast<int>(outcome.navigation_result.forwards());
    run.turns = static_cast<int>(outcome.navigation_result.turns());
  }
  for (std::size_t i = 0; i < run.truth.size(); ++i) {
    const double e = std::hypot(run.truth[i].x_m - run.estimate[i].x_m, run.truth[i].y_m - run.estimate[i].y_m);
    run.ekf_mean_m += e / run.truth.size();
    run.ekf_max_m = std::max(run.ekf_max_m, e);
    run.ekf_final_m = e;
  }
  run.look_ms_median = Median(look_ms);
  run.decide_ms_median = Median(decide_ms);
  if (!options.out_dir.empty()) {
    WriteRunFiles(loop, run, world.name() + " goto, seed " + std::to_string(seed), options.out_dir);
  }
  return run;
}

NavigationSweep Summarize(std::vector<NavigationRun> runs) {
  NavigationSweep s;
  s.worlds = static_cast<int>(runs.size());
  double steps = 0.0, ratio = 0.0;
  int ratio_n = 0;
  for (const NavigationRun& r : runs) {
    s.successes += r.success ? 1 : 0;
    s.collisions += r.collisions;
    steps += r.steps;
    if (!r.success) ++s.failures[r.reason.empty() ? "UNKNOWN" : r.reason];
    if (r.success && r.astar_m > 0.0) {
      ratio += r.path_m / r.astar_m;
      ++ratio_n;
    }
  }
  if (s.worlds > 0) {
    s.success_rate = static_cast<double>(s.successes) / s.worlds;
    s.mean_steps = steps / s.worlds;
  }
  s.path_ratio_vs_astar = ratio_n > 0 ? ratio / ratio_n : 0.0;
  s.runs = std::move(runs);
  return s;
}

StatusOr<RoamingRun> RunRoamingTrial(const proto::World& world, const RoamingEvalOptions& options, std::uint64_t seed) {
  auto made = MakeLoop(world, options.base, seed);
  if (!made.ok()) return made.status();
  Loop& loop = made.value();
  const proto::PlanningOptions planning = PlanningFor(options.base);
  const std::vector<Eigen::Vector2d> wheels = WheelPoints(planning.rover());
  const SimWorld& sim_world = loop.rover->world();
  RoamingRun run;
  run.seed = seed;
  std::vector<Pose2> truth{*loop.drive->TruePose()};
  int window_start = 0;
  NavigationSetup setup;
  setup.planning = planning;
  setup.services = loop.services.get();
  setup.observer = [&](const NavigationStepRecord& r) {
    const Pose2 now = *loop.drive->TruePose();
    run.distance_m += std::hypot(now.x_m - truth.back().x_m, now.y_m - truth.back().y_m);
    truth.push_back(now);
    if (WheelInPit(sim_world, now, wheels)) ++run.pit_entries;
    const Pose2& anchor = truth[window_start];
    if (std::hypot(now.x_m - anchor.x_m, now.y_m - anchor.y_m) > options.lock_radius_m) {
      window_start = static_cast<int>(truth.size()) - 1;
    } else if (static_cast<int>(truth.size()) - 1 - window_start >= options.lock_window_steps) {
      ++run.oscillation_locks;
      window_start = static_cast<int>(truth.size()) - 1;
    }
    if (options.base.verbose) {
      std::fprintf(stderr, "%3u %-7s truth %.2f,%.2f,%.0f pts %zu  %s\n", r.index, ActionName(r.decision.action),
                   now.x_m, now.y_m, RadToDeg(now.yaw_rad), r.terrain_points, r.decision.why.c_str());
    }
  };
  const int collisions_before = loop.drive->stats().collisions;
  RoamBehavior behavior(static_cast<std::uint32_t>(options.steps), setup);
  const Outcome outcome = behavior.Run(loop.context);
  run.collisions = loop.drive->stats().collisions - collisions_before + run.pit_entries;
  run.steps = outcome.has_navigation_result ? static_cast<int>(outcome.navigation_result.steps()) : 0;
  run.oscillation_breaks = outcome.has_navigation_result ? static_cast<int>(outcome.navigation_result.oscillation_breaks()) : 0;
  run.message = outcome.message;
  if (outcome.state != proto::ACK_COMPLETED) run.reason = proto::Reason_Name(outcome.reason);
  return run;
}

}  // namespace rover
