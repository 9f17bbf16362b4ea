#include "rover_server/lab/eval_roaming_acquisition_command.h"

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/options/options_loader.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/lab/roaming_acquisition_eval.h"
#include "rover_server/lab/shard_argument.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/sim/sim_rover.h"

namespace rover {
namespace {

struct Args {
  int steps = 172;
  std::uint64_t seed = 1;
  int seeds = 1;
  std::string shard, out_dir;
  std::vector<std::string> config_files;
  bool json = false, verbose = false;
};

int Fail(const std::string& why) {
  std::cerr << "rover_lab eval roaming-acquisition: " << why << "\n";
  return 2;
}

// The rover's configuration as rover_server loads it.
Status LoadConfig(const std::vector<std::string>& files, NavigationEvalOptions* o) {
  o->deploy_dir = DefaultDeployDir();
  o->config = SimRover::DefaultConfig();
  *o->config.mutable_perception() = DefaultPerceptionOptions();
  *o->config.mutable_estimation() = DefaultEstimationOptions();
  *o->config.mutable_planning() = DefaultPlanningOptions();
  if (Status s = LoadLayeredOptions(o->deploy_dir + "/config", files, &o->config); !s.ok()) return s;
  if (Status s = ValidatePlanningOptions(o->config.planning()); !s.ok()) return s;
  return ValidateEstimationOptions(o->config.estimation());
}

void PrintTable(const SegmentationEvalResult& t) {
  auto pct = [&](int n) { return t.images ? 100.0 * n / t.images : 0.0; };
  std::printf("  table 4.2 over %d segmented images (%d with a collectable sample in the workspace):\n", t.images,
              t.images_with_sample);
  std::printf("    %-18s %5s %7s   thesis (172 images)\n", "category", "images", "percent");
  std::printf("    %-18s %5d %6.2f%%   13  7.56%%\n", "correct sample", t.correct_sample, pct(t.correct_sample));
  std::printf("    %-18s %5d %6.2f%%   148 86.0%%\n", "correct no sample", t.correct_no_sample, pct(t.correct_no_sample));
  std::printf("    %-18s %5d %6.2f%%   4   2.33%%\n", "questionable", t.questionable, pct(t.questionable));
  std::printf("    %-18s %5d %6.2f%%   3   1.74%%\n", "false positive", t.false_positive, pct(t.false_positive));
  std::printf("    %-18s %5d %6.2f%%   4   2.33%%\n", "false negative", t.false_negative, pct(t.false_negative));
  std::printf("    correct %.2f%% (thesis 93.6%%, target >= 98%%), false positives %.2f%% (thesis 1.74%%, target <= 0.5%%)\n",
              t.percent_correct(), t.percent_false_positive());
}

void PrintRun(const RoamingAcquisitionRun& r) {
  std::printf("sample field, seed %llu: %d steps, %.2f m, %d oscillation lock(s), %d collision(s), %d fault(s); "
              "ended %s%s%s\n",
              static_cast<unsigned long long>(r.seed), r.steps,
              r.distance_m, r.oscillation_locks, r.collisions, r.faults, r.end.c_str(), r.end_message.empty() ? "" : ": ",
              r.end_message.c_str());
  std::printf("  acquired %d (%d really in the cache), attempts %d, successes %d, cache %.1f%% full, "
              "interesting skipped %d, uninteresting left %d\n",
              r.acquired, r.acquired_true, r.attempts, r.successes, 100.0 * r.cache_fill, r.skipped_interesting,
              r.left_uninteresting);
  std::printf("  cache: %d sample(s), %d too close to an earlier one (eq. 3.27)%s%s\n", r.cache.samples,
              r.cache.violations, r.cache.why.empty() ? "" : ": ", r.cache.why.c_str());
  PrintTable(r.table_4_2);
  std::printf("  estimate against the truth: max %.2f m, final %.2f m\n", r.estimate_max_m, r.estimate_final_m);
  std::printf("  compute per cycle: median %.1f ms (segmentation %.1f ms)\n", r.cycle_ms_median,
              r.table_4_2.median_time_ms);
}

int Run(const Args& args) {
  RoamingAcquisitionOptions options;
  if (Status s = LoadConfig(args.config_files, &options.base); !s.ok()) return Fail(s.message());
  options.base.verbose = args.verbose;
  options.steps = static_cast<std::uint32_t>(args.steps);
  options.grading.near_m = options.base.config.perception().near_m();
  StatusOr<Shard> shard = ParseShard(args.shard);
  if (!shard.ok()) return Fail(shard.status().message());
  std::vector<RoamingAcquisitionRun> runs;
  for (int i = 0; i < args.seeds; ++i) {
    if (!shard->Takes(i)) continue;
    const std::uint64_t seed = args.seed + static_cast<std::uint64_t>(i);
    auto world = MakeSampleFieldYard(options.base.deploy_dir, seed);
    if (!world.ok()) return Fail(world.status().message());
    RoamingAcquisitionOptions one = options;
    if (!args.out_dir.empty()) one.out_dir = args.seeds > 1 ? args.out_dir + "/seed_" + std::to_string(seed) : args.out_dir;
    auto run = RunRoamingAcquisition(*world, one, seed);
    if (!run.ok()) return Fail("seed " + std::to_string(seed) + ": " + run.status().message());
    if (args.json) {
      std::printf("%s\n", RoamingAcquisitionJson(*run).c_str());
    } else {
      PrintRun(*run);
      if (!one.out_dir.empty()) std::printf("  track, step log and misgraded images in %s\n", one.out_dir.c_str());
    }
    std::fflush(stdout);
    runs.push_back(std::move(run).value());
  }
  if (args.seeds == 1) return 0;
  const RoamingAcquisitionSummary s = SummarizeRoamingAcquisition(runs);
  if (args.json) {
    std::printf("{\"summary\": %s, \"seed\": %llu, \"seeds\": %d, \"shard\": \"%s\"}\n",
                RoamingAcquisitionSummaryJson(s).c_str(), static_cast<unsigned long long>(args.seed), args.seeds,
                args.shard.empty() ? "1/1" : args.shard.c_str());
    return 0;
  }
  std::printf("over %d seed(s) from %llu%s: %d steps, %d oscillation lock(s), %d collision(s), %d fault(s); %d acquired (%d in the cache), "
              "%d of %d attempts succeeded (%.1f%%, target >= 95%%), mean cache fill %.1f%%, %d interesting skipped, "
              "%d cache violation(s); worst estimate error %.2f m; cycle median %.1f ms\n",
              s.runs, static_cast<unsigned long long>(args.seed), args.shard.empty() ? "" : (", shard " + args.shard).c_str(),
              s.steps, s.oscillation_locks, s.collisions, s.faults, s.acquired, s.acquired_true, s.successes, s.attempts,
              100.0 * s.success_rate, 100.0 * s.mean_cache_fill, s.skipped_interesting, s.cache_violations,
              s.estimate_max_m, s.cycle_ms_median);
  PrintTable(s.table_4_2);
  return 0;
}

}  // namespace

void AddEvalRoamingAcquisitionCommand(CLI::App& eval) {
  auto args = std::make_shared<Args>();
  CLI::App* cmd = eval.add_subcommand(
      "roaming-acquisition",
      "thesis 4.6: the cycle (terrain map, sample segmentation and acquisition, obstacle avoidance) for N steps in a "
      "sample field drawn from the seed; every image graded against the truth in table 4.2's categories, "
      "acquisitions, the cache, collisions, faults, compute per cycle");
  cmd->add_option("--steps", args->steps, "cycles to run (thesis: 172)")->check(CLI::Range(1, 2000))->capture_default_str();
  cmd->add_option("--seed", args->seed, "the yard's and the rover's seed (with --seeds: the first)")->capture_default_str();
  cmd->add_option("--seeds", args->seeds, "run seeds S..S+N-1 and print the rates over them")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd->add_option("--shard", args->shard, "run only seeds i with i % N == K - 1 (K/N, 1 <= K <= N)");
  cmd->add_option("--config", args->config_files, "RoverConfig text files merged over deploy/config, as rover_server");
  cmd->add_option("--out", args->out_dir,
                  "write the track over the sky image (track.png, like fig. 4.13), the step log, TUM tracks and "
                  "every misgraded image here (a folder a seed with --seeds)");
  cmd->add_flag("--json", args->json, "one JSON object a seed (and the summary with --seeds)");
  cmd->add_flag("--verbose", args->verbose, "a line a step on stderr");
  cmd->callback([args] {
    const int code = Run(*args);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace rover
