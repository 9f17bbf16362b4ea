#include "rover_server/lab/eval_navigation_command.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/options/options_loader.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/lab/navigation_eval.h"
#include "rover_server/lab/shard_argument.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/sim/sim_rover.h"

namespace rover {
namespace {

struct NavigationArgs {
  int worlds = 10;
  std::uint64_t seed = 1;
  std::string trial;  // unobstructed | obstructed: the thesis's world files
  std::string shard, out_dir, planner = "improved", planning_file, obstacles = "world";
  std::vector<std::string> config_files;
  double tolerance_m = 0.0;
  int max_steps = 0;
  bool json = false, verbose = false, per_run = false, ideal_drive = false;
};

int Fail(const char* what, const std::string& why) {
  std::cerr << "rover_lab eval " << what << ": " << why << "\n";
  return 2;
}

// The rover's configuration as rover_server loads it, with a planning file merged over it.
Status LoadConfig(const std::vector<std::string>& files, const std::string& planning_file, NavigationEvalOptions* o) {
  o->deploy_dir = DefaultDeployDir();
  o->config = SimRover::DefaultConfig();
  *o->config.mutable_perception() = DefaultPerceptionOptions();
  *o->config.mutable_estimation() = DefaultEstimationOptions();
  *o->config.mutable_planning() = DefaultPlanningOptions();
  if (Status s = LoadLayeredOptions(o->deploy_dir + "/config", files, &o->config); !s.ok()) return s;
  if (!planning_file.empty()) {
    if (Status s = MergeTextProtoFile(planning_file, o->config.mutable_planning()); !s.ok()) return s;
  }
  if (Status s = ValidatePlanningOptions(o->config.planning()); !s.ok()) return s;
  return ValidateEstimationOptions(o->config.estimation());
}

void PrintRunJson(const NavigationRun& r) {
  std::printf("{\"seed\": %llu, \"success\": %s, \"reason\": \"%s\", \"steps\": %d, \"turns\": %d, \"collisions\": %d, "
              "\"true_final_error_m\": %.4f, \"path_m\": %.3f, \"astar_m\": %.3f, \"ekf_mean_m\": %.4f, "
              "\"ekf_max_m\": %.4f, \"ekf_final_m\": %.4f, \"look_ms_median\": %.2f, \"decide_ms_median\": %.3f}\n",
              static_cast<unsigned long long>(r.seed), r.success ? "true" : "false", r.reason.c_str(), r.steps, r.turns,
              r.collisions, r.true_final_error_m, r.path_m, r.astar_m, r.ekf_mean_m, r.ekf_max_m, r.ekf_final_m,
              r.look_ms_median, r.decide_ms_median);
}

void PrintRunText(const NavigationRun& r) {
  std::printf("seed %llu: %s%s%s  %d steps (%d turns), true error %.3f m, path %.2f m (A* %.2f m), EKF mean %.3f "
              "max %.3f final %.3f m, %d collision(s)\n",
              static_cast<unsigned long long>(r.seed), r.success ? "reached" : "FAILED", r.success ? "" : " ",
              r.success ? "" : r.reason.c_str(), r.steps, r.turns, r.true_final_error_m, r.path_m, r.astar_m,
              r.ekf_mean_m, r.ekf_max_m, r.ekf_final_m, r.collisions);
  if (!r.success) std::printf("  %s\n", r.message.c_str());
}

int RunTrial(const NavigationArgs& args, NavigationEvalOptions options) {
  const std::string file = args.trial == "unobstructed" ? "worlds/unobstructed_goal.textproto"
                                                        : "worlds/obstructed_goal.textproto";
  proto::World world;
  const std::string path = (std::filesystem::path(options.deploy_dir) / file).string();
  if (Status s = MergeTextProtoFile(path, &world); !s.ok()) return Fail("navigation", s.message());
  // The trial's own fill for the seed, as eval localization draws it.
  if (world.has_random()) world.mutable_random()->set_seed(world.random().seed() + 7919 * args.seed);
  options.out_dir = args.out_dir;
  auto run = RunGotoTrial(world, options, args.seed);
  if (!run.ok()) return Fail("navigation", run.status().message());
  const NavigationRun& r = *run;
  if (args.json) {
    std::printf("{\"trial\": \"%s\", \"seed\": %llu, \"reached\": %s, \"reason\": \"%s\", \"iterations\": %d, "
                "\"turns\": %d, \"forwards\": %d, \"collisions\": %d, \"true_final_error_m\": %.4f, "
                "\"error\": {\"final_m\": %.4f, \"max_m\": %.4f, \"mean_m\": %.4f}, \"path_m\": %.3f, "
                "\"astar_m\": %.3f}\n",
                args.trial.c_str(), static_cast<unsigned long long>(args.seed), r.success ? "true" : "false",
                r.reason.c_str(), r.steps, r.turns, r.forwards, r.collisions, r.true_final_error_m, r.ekf_final_m,
                r.ekf_max_m, r.ekf_mean_m, r.path_m, r.astar_m);
  } else {
    std::printf("%s goal trial, seed %llu: %s in %d iterations (%d turns, %d forward), %d collision(s)\n",
                args.trial.c_str(), static_cast<unsigned long long>(args.seed),
                r.success ? "reached" : ("NOT reached (" + r.reason + ")").c_str(), r.steps, r.turns, r.forwards,
                r.collisions);
    std::printf("  true distance to the goal at the end %.3f m; path %.2f m against A* %.2f m\n", r.true_final_error_m,
                r.path_m, r.astar_m);
    std::printf("  estimate error: final %.3f m, max %.3f m, mean %.3f m\n", r.ekf_final_m, r.ekf_max_m, r.ekf_mean_m);
    if (!args.out_dir.empty()) std::printf("  tracks and plots in %s\n", args.out_dir.c_str());
  }
  return 0;
}

int RunNavigation(const NavigationArgs& args) {
  NavigationEvalOptions options;
  if (Status s = LoadConfig(args.config_files, args.planning_file, &options); !s.ok()) {
    return Fail("navigation", s.message());
  }
  options.planner = args.planner == "thesis" ? proto::PLANNER_THESIS : proto::PLANNER_IMPROVED;
  options.tolerance_m = args.tolerance_m;
  options.max_steps = static_cast<std::uint32_t>(args.max_steps);
  options.verbose = args.verbose;
  options.ideal_drive = args.ideal_drive;
  options.obstacles_from_world_map = args.obstacles == "world";
  if (!args.trial.empty()) return RunTrial(args, options);
  StatusOr<Shard> shard = ParseShard(args.shard);
  if (!shard.ok()) return Fail("navigation", shard.status().message());
  const double half_width = 0.5 * options.config.planning().rover().frontal_width_m();
  std::vector<NavigationRun> runs;
  for (int i = 0; i < args.worlds; ++i) {
    if (!shard->Takes(i)) continue;
    const std::uint64_t seed = args.seed + static_cast<std::uint64_t>(i);
    const proto::World world = MakeObstructedYard(seed, half_width);
    NavigationEvalOptions one = options;
    if (!args.out_dir.empty()) one.out_dir = args.out_dir + "/world_" + std::to_string(seed);
    auto run = RunGotoTrial(world, one, seed);
    if (!run.ok()) return Fail("navigation", "world " + std::to_string(seed) + ": " + run.status().message());
    if (args.per_run) {
      args.json ? PrintRunJson(*run) : PrintRunText(*run);
      std::fflush(stdout);
    } else if (!args.json) {
      std::fprintf(stderr, "world %llu: %s\n", static_cast<unsigned long long>(seed),
                   run->success ? "reached" : run->reason.c_str());
    }
    runs.push_back(std::move(run).value());
  }
  const NavigationSweep s = Summarize(std::move(runs));
  std::string failures;
  for (const auto& [reason, count] : s.failures) {
    failures += (failures.empty() ? "" : ", ") + ("\"" + reason + "\": " + std::to_string(count));
  }
  if (args.json) {
    std::printf("{\"worlds\": %d, \"success_rate\": %.4f, \"collisions\": %d, \"mean_steps\": %.2f, "
                "\"path_ratio_vs_astar\": %.4f, \"failures\": {%s}, \"seed\": %llu, \"shard\": \"%s\", "
                "\"planner\": \"%s\"}\n",
                s.worlds, s.success_rate, s.collisions, s.mean_steps, s.path_ratio_vs_astar, failures.c_str(),
                static_cast<unsigned long long>(args.seed), args.shard.empty() ? "1/1" : args.shard.c_str(),
                args.planner.c_str());
  } else {
    std::printf("%d obstructed yards (seed %llu%s, %s planner): %d reached within 0.3 m (%.1f%%), %d collision(s), "
                "mean %.1f steps, path %.3f x the A* path (over the reached)\n",
                s.worlds, static_cast<unsigned long long>(args.seed), args.shard.empty() ? "" : (", shard " + args.shard).c_str(),
                args.planner.c_str(), s.successes, 100.0 * s.success_rate, s.collisions, s.mean_steps,
                s.path_ratio_vs_astar);
    if (!s.failures.empty()) std::printf("  failures: %s\n", failures.c_str());
  }
  return 0;
}

struct RoamingArgs {
  int steps = 200;
  std::uint64_t seed = 1;
  int seeds = 1;
  std::string shard, planning_file;
  std::vector<std::string> config_files;
  bool json = false, verbose = false;
};

int RunRoaming(const RoamingArgs& args) {
  RoamingEvalOptions options;
  if (Status s = LoadConfig(args.config_files, args.planning_file, &options.base); !s.ok()) {
    return Fail("roaming", s.message());
  }
  options.steps = args.steps;
  options.base.verbose = args.verbose;
  StatusOr<Shard> shard = ParseShard(args.shard);
  if (!shard.ok()) return Fail("roaming", shard.status().message());
  for (int i = 0; i < args.seeds; ++i) {
    if (!shard->Takes(i)) continue;
    const std::uint64_t seed = args.seed + static_cast<std::uint64_t>(i);
    auto run = RunRoamingTrial(MakeDenseRockField(seed), options, seed);
    if (!run.ok()) return Fail("roaming", run.status().message());
    const RoamingRun& r = *run;
    if (args.json) {
      std::printf("{\"seed\": %llu, \"steps\": %d, \"collisions\": %d, \"oscillation_locks\": %d, \"distance_m\": %.3f, "
                  "\"oscillation_breaks\": %d, \"reason\": \"%s\"}\n",
                  static_cast<unsigned long long>(seed), r.steps, r.collisions, r.oscillation_locks, r.distance_m,
                  r.oscillation_breaks, r.reason.c_str());
    } else {
      std::printf("roaming, seed %llu: %d steps, %.2f m, %d collision(s), %d oscillation lock(s), %d oscillation "
                  "break(s)%s%s\n",
                  static_cast<unsigned long long>(seed), r.steps, r.distance_m, r.collisions, r.oscillation_locks,
                  r.oscillation_breaks, r.reason.empty() ? "" : "; stopped: ", r.reason.empty() ? "" : r.message.c_str());
    }
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

void AddEvalNavigationCommands(CLI::App& eval) {
  auto args = std::make_shared<NavigationArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "navigation", "goto closed-loop in random obstructed yards (simulated stereo, terrain map, EKF, planner, drive); "
                    "success = the TRUE position within 0.3 m of the goal. With --trial, the thesis's goal runs "
                    "(figs. 4.11-4.12)");
  cmd->add_option("--worlds", args->worlds, "random obstructed yards to run")->check(CLI::Range(1, 100000))->capture_default_str();
  cmd->add_option("--seed", args->seed, "first yard's seed (yard i uses seed + i)")->capture_default_str();
  cmd->add_option("--trial", args->trial, "unobstructed or obstructed: the thesis's goal trial in its world file")
      ->check(CLI::IsMember({"unobstructed", "obstructed"}));
  cmd->add_option("--shard", args->shard, "run only yards i with i % N == K - 1 (K/N, 1 <= K <= N)");
  cmd->add_option("--planner", args->planner, "thesis or improved")->check(CLI::IsMember({"thesis", "improved"}))
      ->capture_default_str();
  cmd->add_option("--planning", args->planning_file, "PlanningOptions text file merged over the rover's");
  cmd->add_option("--config", args->config_files, "RoverConfig text files merged over deploy/config, as rover_server");
  cmd->add_option("--tolerance", args->tolerance_m, "the goto's arrival tolerance by its estimate (default 0.3 m)");
  cmd->add_option("--max-steps", args->max_steps, "the goto's step limit (default 400)")->check(CLI::Range(0, 2000));
  cmd->add_option("--out", args->out_dir, "write TUM tracks (truth, estimate) and PNG plots here");
  cmd->add_flag("--json", args->json, "print the summary (and with --per-run each run) as JSON");
  cmd->add_flag("--per-run", args->per_run, "print a line a yard");
  cmd->add_option("--obstacles", args->obstacles, "where goto's map obstacles come from: world (map) or terrain (the latest map)")
      ->check(CLI::IsMember({"world", "terrain"}))
      ->capture_default_str();
  cmd->add_flag("--ideal-drive", args->ideal_drive,
                "no slip or drift: the estimate is the truth, so the planner is measured apart from the estimator");
  cmd->add_flag("--verbose", args->verbose, "a line a step on stderr");
  cmd->callback([args] {
    const int code = RunNavigation(*args);
    if (code != 0) throw CLI::RuntimeError(code);
  });

  auto roam = std::make_shared<RoamingArgs>();
  CLI::App* r = eval.add_subcommand("roaming", "roam closed-loop in a dense rock field (reactive avoidance, thesis 3.2): "
                                               "steps, collisions, oscillation locks, distance");
  r->add_option("--steps", roam->steps, "steps to roam")->check(CLI::Range(1, 2000))->capture_default_str();
  r->add_option("--seed", roam->seed, "the field's and the rover's seed")->capture_default_str();
  r->add_option("--seeds", roam->seeds, "run this many seeds from --seed on")->check(CLI::Range(1, 100000))
      ->capture_default_str();
  r->add_option("--shard", roam->shard, "run only seeds i with i % N == K - 1 (K/N, 1 <= K <= N)");
  r->add_option("--planning", roam->planning_file, "PlanningOptions text file merged over the rover's");
  r->add_option("--config", roam->config_files, "RoverConfig text files merged over deploy/config, as rover_server");
  r->add_flag("--json", roam->json, "one JSON object a run");
  r->add_flag("--verbose", roam->verbose, "a line a step on stderr");
  r->callback([roam] {
    const int code = RunRoaming(*roam);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace rover
