#include "rover_server/lab/estimation_commands.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/options/options_loader.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/estimation/icp_registration.h"
#include "rover_server/lab/localization_eval.h"
#include "rover_server/lab/ply_reader.h"
#include "rover_server/lab/shard_argument.h"
#include "rover_server/sim/sim_rover.h"

namespace rover {
namespace {

struct RegisterArgs {
  std::string source, target, init, options_file;
  bool json = false;
};

int RunRegister(const RegisterArgs& args) {
  auto fail = [](const std::string& why) {
    std::cerr << "rover_lab register: " << why << "\n";
    return 2;
  };
  proto::EstimationOptions estimation = DefaultEstimationOptions();
  if (!args.options_file.empty()) {
    if (Status s = MergeTextProtoFile(args.options_file, estimation.mutable_registration()); !s.ok()) return fail(s.message());
  }
  if (Status s = ValidateEstimationOptions(estimation); !s.ok()) return fail(s.message());
  Eigen::Isometry3d initial = Eigen::Isometry3d::Identity();
  if (!args.init.empty()) {
    double v[4];
    char tail = 0;
    if (std::sscanf(args.init.c_str(), "%lf,%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &v[3], &tail) != 4 ||
        !std::isfinite(v[0] + v[1] + v[2] + v[3])) {
      return fail("--init wants x,y,z,yaw_deg (four numbers), got '" + args.init + "'");
    }
    initial.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    initial.linear() = Eigen::AngleAxisd(v[3] * 3.14159265358979323846 / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  }
  auto source = ReadPlyVertices(args.source);
  if (!source.ok()) return fail(source.status().message());
  auto target = ReadPlyVertices(args.target);
  if (!target.ok()) return fail(target.status().message());
  IcpRegistration registration(estimation.registration(), *target);
  const RegistrationResult r = registration.Register(*source, initial);
  const Eigen::Matrix3d& R = r.motion.R;
  const Eigen::Vector3d& T = r.motion.T;
  if (args.json) {
    std::printf("{\"R\": [[%.9f, %.9f, %.9f], [%.9f, %.9f, %.9f], [%.9f, %.9f, %.9f]], \"T\": [%.9f, %.9f, %.9f], "
                "\"residual_m\": %.6f, \"pairs\": %d, \"iterations\": %d, \"time_ms\": %.3f, \"converged\": %s, "
                "\"accepted\": %s, \"refusal\": \"%s\"}\n",
                R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2), T.x(), T.y(), T.z(),
                r.residual_m, r.pairs, r.iterations, r.time_ms, r.converged ? "true" : "false",
                r.accepted ? "true" : "false", r.refusal.c_str());
  } else {
    const Eigen::Vector3d planar = PlanarMotion(r.motion);
    std::printf("%s: %zu points onto %s: %zu points\n", args.source.c_str(), source->size(), args.target.c_str(),
                target->size());
    std::printf("  %s after %d iterations%s: %d pairs, residual %.2f mm, %.2f ms\n",
                r.accepted ? "registered" : "refused", r.iterations, r.converged ? " (converged)" : " (not converged)",
                r.pairs, 1000 * r.residual_m, r.time_ms);
    if (!r.accepted) std::printf("  why: %s\n", r.refusal.c_str());
    std::printf("  R = [%.6f %.6f %.6f; %.6f %.6f %.6f; %.6f %.6f %.6f]\n", R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1),
                R(1, 2), R(2, 0), R(2, 1), R(2, 2));
    std::printf("  T = [%.6f %.6f %.6f] m; planar: %.4f m, %.4f m, %.3f deg about z\n", T.x(), T.y(), T.z(), planar(0),
                planar(1), planar(2) * 180.0 / 3.14159265358979323846);
  }
  return r.accepted ? 0 : 1;
}

struct LocalizationArgs {
  std::string trial = "reactive";
  std::uint64_t seed = 1;
  int seeds = 1;
  int max_iterations = 0;
  std::string out_dir, options_file, shard;
  std::vector<std::string> config_files;
  bool json = false;
};

void PrintRun(const LocalizationEvalResult& r, bool json) {
  if (json) {
    std::printf("{\"trial\": \"%s\", \"seed\": %llu, \"distance_m\": %.3f, \"iterations\": %d, \"turns\": %d, "
                "\"forwards\": %d, \"backups\": %d, \"collisions\": %d, \"reached_goal\": %s, "
                "\"registration\": {\"accepted\": %d, \"refused\": %d}, "
                "\"ekf\": {\"mean_m\": %.4f, \"max_m\": %.4f, \"final_m\": %.4f, \"heading_mean_deg\": %.3f}, "
                "\"dead_reckoning\": {\"mean_m\": %.4f, \"max_m\": %.4f, \"final_m\": %.4f, \"heading_mean_deg\": %.3f}, "
                "\"cycle_ms_median\": %.3f}\n",
                r.trial.c_str(), static_cast<unsigned long long>(r.seed), r.distance_m, r.iterations, r.turns, r.forwards,
                r.backups, r.collisions, r.reached_goal ? "true" : "false", r.accepted, r.refused, r.ekf.mean_m,
                r.ekf.max_m, r.ekf.final_m, r.ekf.heading_mean_deg, r.dead_reckoning.mean_m, r.dead_reckoning.max_m,
                r.dead_reckoning.final_m, r.dead_reckoning.heading_mean_deg, r.cycle_ms_median);
    return;
  }
  std::printf("%s trial, seed %llu: %.2f m driven in %d iterations (%d forward, %d left, %d right, %d back)%s\n",
              r.trial.c_str(), static_cast<unsigned long long>(r.seed), r.distance_m, r.iterations, r.forwards,
              r.left_turns, r.right_turns, r.backups,
              r.trial == "reactive" ? "" : (r.reached_goal ? ", goal reached" : ", goal NOT reached"));
  std::printf("  registrations: %d fused, %d refused or gated; median cycle %.1f ms (map + registration + filter)\n",
              r.accepted, r.refused, r.cycle_ms_median);
  std::printf("  position error     mean     max   final   heading mean\n");
  std::printf("  EKF              %6.3f  %6.3f  %6.3f   %6.2f deg\n", r.ekf.mean_m, r.ekf.max_m, r.ekf.final_m,
              r.ekf.heading_mean_deg);
  std::printf("  dead reckoning   %6.3f  %6.3f  %6.3f   %6.2f deg\n", r.dead_reckoning.mean_m, r.dead_reckoning.max_m,
              r.dead_reckoning.final_m, r.dead_reckoning.heading_mean_deg);
}

int RunLocalization(const LocalizationArgs& args) {
  auto fail = [](const std::string& why) {
    std::cerr << "rover_lab eval localization: " << why << "\n";
    return 2;
  };
  LocalizationEvalOptions options;
  options.trial = args.trial;
  options.max_iterations = args.max_iterations;
  options.deploy_dir = DefaultDeployDir();
  // The rover's own configuration, as rover_server loads it.
  options.config = SimRover::DefaultConfig();
  *options.config.mutable_perception() = DefaultPerceptionOptions();
  *options.config.mutable_estimation() = DefaultEstimationOptions();
  if (Status s = LoadLayeredOptions(options.deploy_dir + "/config", args.config_files, &options.config); !s.ok()) {
    return fail(s.message());
  }
  if (!args.options_file.empty()) {
    if (Status s = MergeTextProtoFile(args.options_file, options.config.mutable_estimation()); !s.ok()) {
      return fail(s.message());
    }
  }
  if (Status s = ValidateEstimationOptions(options.config.estimation()); !s.ok()) return fail(s.message());
  StatusOr<Shard> shard = ParseShard(args.shard);
  if (!shard.ok()) return fail(shard.status().message());
  std::vector<LocalizationEvalResult> runs;
  for (int i = 0; i < args.seeds; ++i) {
    if (!shard->Takes(i)) continue;
    options.seed = args.seed + static_cast<std::uint64_t>(i);
    options.out_dir = args.out_dir.empty() ? "" : (args.seeds > 1 ? args.out_dir + "/seed_" + std::to_string(options.seed)
                                                                 : args.out_dir);
    auto run = RunLocalizationTrial(options);
    if (!run.ok()) return fail(run.status().message());
    PrintRun(*run, args.json);
    std::fflush(stdout);
    runs.push_back(std::move(run).value());
  }
  if (runs.size() > 1) {
    double ekf_mean = 0, ekf_max = 0, ekf_heading = 0, dr_mean = 0, dr_max = 0, worst = 0;
    for (const auto& r : runs) {
      ekf_mean += r.ekf.mean_m;
      ekf_max += r.ekf.max_m;
      ekf_heading += r.ekf.heading_mean_deg;
      dr_mean += r.dead_reckoning.mean_m;
      dr_max += r.dead_reckoning.max_m;
      worst = std::max(worst, r.ekf.max_m);
    }
    const double n = static_cast<double>(runs.size());
    if (args.json) {
      std::printf("{\"summary\": {\"trial\": \"%s\", \"runs\": %zu, \"ekf_mean_m\": %.4f, \"ekf_max_m\": %.4f, "
                  "\"ekf_worst_max_m\": %.4f, \"ekf_heading_mean_deg\": %.3f, \"dead_reckoning_mean_m\": %.4f, "
                  "\"dead_reckoning_max_m\": %.4f}}\n",
                  args.trial.c_str(), runs.size(), ekf_mean / n, ekf_max / n, worst, ekf_heading / n, dr_mean / n,
                  dr_max / n);
    } else {
      std::printf("over %zu runs: EKF mean %.3f m, max %.3f m (worst %.3f m), heading %.2f deg; dead reckoning mean "
                  "%.3f m, max %.3f m\n",
                  runs.size(), ekf_mean / n, ekf_max / n, worst, ekf_heading / n, dr_mean / n, dr_max / n);
    }
  }
  return 0;
}

}  // namespace

void AddRegisterCommand(CLI::App& app) {
  auto args = std::make_shared<RegisterArgs>();
  CLI::App* cmd = app.add_subcommand(
      "register", "find the rigid motion with p_target = R p_source + T between two PLY clouds (Zhang's ICP, thesis "
                  "3.3.1); exit 0 registered, 1 refused, 2 bad input");
  cmd->add_option("--source", args->source, "PLY cloud to move (ASCII or binary, x y z)")->required();
  cmd->add_option("--target", args->target, "PLY cloud to move it onto")->required();
  cmd->add_option("--init", args->init, "initial guess x,y,z,yaw_deg (default: identity)");
  cmd->add_option("--options", args->options_file, "RegistrationOptions text file merged over the thesis defaults");
  cmd->add_flag("--json", args->json, "print R, T, residual_m, pairs, iterations, time_ms, converged as JSON");
  cmd->callback([args] {
    const int code = RunRegister(*args);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

void AddEvalLocalizationCommand(CLI::App& eval) {
  auto args = std::make_shared<LocalizationArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "localization", "drive a thesis trial in the simulated yard with the full loop (render, terrain map, "
                      "registration, EKF) and grade each step against the true pose (thesis table 4.1)");
  cmd->add_option("--trial", args->trial, "reactive (6 m roam in roaming_yard), unobstructed or obstructed (to the "
                                          "goal of their yards)")
      ->check(CLI::IsMember(LocalizationTrials()))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "the yard's fill, slip, noise and route")->capture_default_str();
  cmd->add_option("--seeds", args->seeds, "run this many seeds from --seed on, and summarize")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd->add_option("--shard", args->shard, "run only the seeds i with i % N == K - 1 (K/N, 1 <= K <= N), for parallel sweeps");
  cmd->add_option("--iterations", args->max_iterations, "moves to make (default: the trial's own)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--config", args->config_files, "RoverConfig text files merged over deploy/config, as rover_server");
  cmd->add_option("--options", args->options_file, "EstimationOptions text file merged over the rover's");
  cmd->add_option("--out", args->out_dir, "write TUM trajectories (truth, EKF, dead reckoning) and PNG plots here");
  cmd->add_flag("--json", args->json, "one JSON object a run (and a summary line with --seeds)");
  cmd->callback([args] {
    const int code = RunLocalization(*args);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace rover
