// sim_drive_eval: how far dead reckoning drifts on seeded thesis-4.4-like roaming runs with the
// simulated drive, to tune SimDriveOptions against thesis table 4.1 (mean 1.34 m, max 2.83 m).
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/options/options_loader.h"
#include "rover_server/sim/roaming_eval.h"
#include "rover_server/sim/sim_drive.h"
#include "rover_server/sim/world.h"

int main(int argc, char** argv) {
  CLI::App app{"sim_drive_eval: dead-reckoning error of the simulated drive on seeded roaming runs"};
  std::string world_path = rover::DefaultDeployDir() + "/worlds/roaming_yard.textproto";
  std::vector<std::string> option_files;
  int runs = 50;
  long long first_seed = 1;
  bool json = false, per_run = false;
  rover::RoamingRunOptions run;
  app.add_option("--world", world_path, "World text file")->capture_default_str();
  app.add_option("--options", option_files,
                 "SimDriveOptions text file(s) merged over the defaults, in order");
  app.add_option("--runs", runs, "number of seeded runs")->check(CLI::Range(1, 100000))->capture_default_str();
  app.add_option("--first-seed", first_seed, "seed of the first run; runs use consecutive seeds")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--forwards", run.forward_moves, "forward moves per run")->capture_default_str();
  app.add_option("--wander", run.wander_turn_probability, "probability of a wandering turn bout")
      ->capture_default_str();
  app.add_flag("--per-run", per_run, "print one line per run");
  app.add_flag("--json", json, "print the summary as JSON");
  CLI11_PARSE(app, argc, argv);

  auto world = rover::SimWorld::LoadFile(world_path);
  if (!world.ok()) {
    std::cerr << "sim_drive_eval: " << world.status().message() << "\n";
    return 2;
  }
  rover::proto::SimDriveOptions options = rover::DefaultSimDriveOptions();
  for (const auto& file : option_files) {
    if (auto s = rover::MergeTextProtoFile(file, &options); !s.ok()) {
      std::cerr << "sim_drive_eval: " << s.message() << "\n";
      return 2;
    }
  }
  if (auto s = rover::ValidateSimDriveOptions(options); !s.ok()) {
    std::cerr << "sim_drive_eval: invalid options: " << s.message() << "\n";
    return 2;
  }

  std::vector<rover::RoamingRunResult> results;
  for (int i = 0; i < runs; ++i) {
    const auto seed = static_cast<std::uint64_t>(first_seed + i);
    results.push_back(rover::RunRoaming(*world, options, seed, run));
    const auto& r = results.back();
    if (per_run && !json) {
      std::printf("seed %3llu  F %2d  L %2d  R %2d  coll %2d  climbs %3d  snags %2d  path %.2f m  "
                  "net %.2f m  DR mean %.2f  max %.2f  final %.2f m\n",
                  static_cast<unsigned long long>(seed), r.forwards, r.left_turns, r.right_turns,
                  r.collisions, r.rock_climbs, r.snags, r.true_path_m, r.net_displacement_m,
                  r.mean_error_m, r.max_error_m, r.final_error_m);
    }
  }
  const rover::RoamingSummary s = rover::Summarize(results);
  if (json) {
    std::printf(
        "{\"runs\": %d, \"mean_of_mean_error_m\": %.4f, \"mean_of_max_error_m\": %.4f, "
        "\"max_of_max_error_m\": %.4f, \"mean_final_error_m\": %.4f, \"mean_forwards\": %.2f, "
        "\"mean_turns\": %.2f, \"mean_collisions\": %.2f, \"mean_true_path_m\": %.3f, "
        "\"mean_net_displacement_m\": %.3f, \"mean_rock_climbs\": %.2f, \"mean_snags\": %.2f}\n",
        s.runs, s.mean_of_mean_error_m, s.mean_of_max_error_m, s.max_of_max_error_m,
        s.mean_final_error_m, s.mean_forwards, s.mean_turns, s.mean_collisions, s.mean_true_path_m,
        s.mean_net_displacement_m, s.mean_rock_climbs, s.mean_snags);
  } else {
    std::printf("%d runs on %s\n", s.runs, world->spec().name().c_str());
    std::printf("  moves: %.1f forwards, %.1f turns, %.2f collisions; %.1f rock climbs, %.2f snags per run\n",
                s.mean_forwards, s.mean_turns, s.mean_collisions, s.mean_rock_climbs, s.mean_snags);
    std::printf("  true path %.2f m, net displacement %.2f m\n", s.mean_true_path_m,
                s.mean_net_displacement_m);
    std::printf("  dead-reckoning error: mean %.2f m, max %.2f m (mean over runs; worst run %.2f m), "
                "final %.2f m\n",
                s.mean_of_mean_error_m, s.mean_of_max_error_m, s.max_of_max_error_m,
                s.mean_final_error_m);
    std::printf("  thesis table 4.1, reactive run: mean 1.34 m, max 2.83 m\n");
  }
  return 0;
}
