#include "rover_server/lab/eval_segmentation_command.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "common/options/options_loader.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/lab/segmentation_eval.h"
#include "rover_server/lab/shard_argument.h"
#include "rover_server/segmentation/segmentation_options.h"

namespace rover {
namespace {

struct EvalSegmentationArgs {
  std::string calib = DefaultDeployDir() + "/calibration/sim_stereo_256x243.yml";
  std::string options_file;
  std::string shard;
  bool json = false, per_image = false;
  SegmentationEvalOptions eval;
};

int Fail(const std::string& message) {
  std::cerr << "rover_lab eval segmentation: " << message << "\n";
  return 2;
}

int Run(const EvalSegmentationArgs& args) {
  // The thesis's segmentation unless --options says otherwise (deploy/presets/ holds measured ones).
  proto::SegmentationOptions options = DefaultSegmentationOptions();
  if (!args.options_file.empty()) {
    if (Status s = MergeTextProtoFile(args.options_file, &options); !s.ok()) return Fail(s.message());
  }
  if (Status s = ValidateSegmentationOptions(options); !s.ok()) return Fail(s.message());
  SegmentationEvalOptions eval = args.eval;
  StatusOr<Shard> shard = ParseShard(args.shard);
  if (!shard.ok()) return Fail(shard.status().message());
  eval.shard_index = shard->index;
  eval.shard_count = shard->count;
  if (!eval.out_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(eval.out_dir, error);
    if (error) return Fail("cannot create " + eval.out_dir + ": " + error.message());
  }
  auto rig = ReadStereoRigYaml(args.calib);
  if (!rig.ok()) return Fail(rig.status().message());
  eval.near_m = DefaultPerceptionOptions().near_m();  // as the rover's segment command locates
  auto result = EvaluateSegmentationOnSim(*rig, options, eval);
  if (!result.ok()) return Fail(result.status().message());
  const SegmentationEvalResult& r = *result;
  if (args.json) {
    std::printf("%s\n", SegmentationResultJson(r).c_str());
    return 0;
  }
  auto pct = [&](int n) { return r.images ? 100.0 * n / r.images : 0.0; };
  std::printf("%d rendered pairs (seed %llu%s), %d with a collectable sample in the workspace\n", r.images,
              static_cast<unsigned long long>(eval.seed), args.shard.empty() ? "" : (", shard " + args.shard).c_str(),
              r.images_with_sample);
  std::printf("  %-18s %6s %7s\n", "category", "images", "percent");
  std::printf("  %-18s %6d %6.2f%%\n", "correct sample", r.correct_sample, pct(r.correct_sample));
  std::printf("  %-18s %6d %6.2f%%\n", "correct no sample", r.correct_no_sample, pct(r.correct_no_sample));
  std::printf("  %-18s %6d %6.2f%%\n", "questionable", r.questionable, pct(r.questionable));
  std::printf("  %-18s %6d %6.2f%%\n", "false positive", r.false_positive, pct(r.false_positive));
  std::printf("  %-18s %6d %6.2f%%\n", "false negative", r.false_negative, pct(r.false_negative));
  std::printf("  correct: %.2f%% (thesis table 4.2: 93.6%% of 172), false positives %.2f%% (thesis: 1.74%%)\n",
              r.percent_correct(), r.percent_false_positive());
  if (std::isfinite(r.centroid_error_median_m)) {
    std::printf("  centroid 3-D error: median %.1f mm over %zu found samples\n", 1000 * r.centroid_error_median_m,
                r.centroid_errors_m.size());
  }
  std::printf("  segmentation time: median %.2f ms a pair\n", r.median_time_ms);
  if (args.per_image) {
    for (const SegmentationEvalImage& m : r.per_image) {
      if (m.grade == SegmentationGrade::kCorrectNoSample || m.grade == SegmentationGrade::kCorrectSample) continue;
      std::printf("  image %4d  %-17s truth %d found %d  %s\n", m.index, SegmentationGradeName(m.grade),
                  m.samples_in_workspace, m.samples_found, m.why.c_str());
    }
  }
  return 0;
}

}  // namespace

void AddEvalSegmentationCommand(CLI::App& eval) {
  auto args = std::make_shared<EvalSegmentationArgs>();
  CLI::App* cmd = eval.add_subcommand(
      "segmentation", "sample segmentation of rendered pairs graded in thesis table 4.2's categories");
  cmd->add_option("--images", args->eval.images, "rendered pairs (thesis: 172)")->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", args->eval.seed, "seed of the yards, poses and sensor noise");
  cmd->add_option("--calib", args->calib, "the calibration the rover uses")->capture_default_str();
  cmd->add_option("--options", args->options_file, "SegmentationOptions text file merged over the defaults");
  cmd->add_option("--shard", args->shard, "grade only shard K of N (images i with i % N == K - 1)");
  cmd->add_option("--out", args->eval.out_dir, "write an overlay of every misclassified image into this directory");
  cmd->add_flag("--json", args->json, "print the figures as JSON");
  cmd->add_flag("--per-image", args->per_image, "list every misclassified image and why");
  cmd->callback([args] {
    const int code = Run(*args);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace rover
