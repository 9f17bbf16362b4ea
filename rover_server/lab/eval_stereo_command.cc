#include "rover_server/lab/eval_stereo_command.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/options/options_loader.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/lab/pose_argument.h"
#include "rover_server/lab/shard_argument.h"
#include "rover_server/lab/stereo_eval.h"
#include "rover_server/sim/stereo_renderer.h"

namespace rover {
namespace {

struct EvalStereoArgs {
  std::string world = DefaultDeployDir() + "/worlds/roaming_yard.textproto";
  std::string calib;
  std::string options_file;
  int level = 0;
  bool json = false, measured_band = false, full_res = false, per_map = false;
  std::vector<std::string> pose_texts;
  std::string peer, shard;
  StereoEvalOptions eval;
};

// One row a map: its number (to grade it alone with --map) and pose, its points and bad points,
// and its rock pixels inside the look-ahead, covered and uncovered by why (the summary's four
// classes).
void PrintPerMapTable(const StereoEvalResult& r) {
  std::printf("  map  pose (x m, y m, yaw deg)   points  <1.5m  bad   rock px  covered  seen-covered  unseen  "
              "outside  unmatched  never  ms\n");
  for (const StereoEvalMap& m : r.per_map) {
    const std::size_t seen = m.rock_pixels - m.unseen;
    char covered[16] = "-", seen_covered[16] = "-";
    if (m.rock_pixels) std::snprintf(covered, sizeof(covered), "%.1f%%", 100.0 * m.rock_mesh_covered / m.rock_pixels);
    if (seen) std::snprintf(seen_covered, sizeof(seen_covered), "%.1f%%", 100.0 * m.rock_mesh_covered / seen);
    std::printf("  %3d  %6.3f,%6.3f,%7.1f     %6zu %6zu %4zu   %7zu  %7s  %12s  %6zu  %7zu  %9zu  %5zu  %.2f\n",
                m.index, m.pose.x_m, m.pose.y_m, RadToDeg(m.pose.yaw_rad), m.points, m.points_in_lookahead, m.bad_in_lookahead,
                m.rock_pixels, covered, seen_covered, m.unseen, m.outside_area, m.unmatched, m.not_interesting,
                m.time_ms);
  }
}

// A median in metres for --json: null where there was nothing to take it of (no point at 0.4-0.6 m,
// say), since JSON has no NaN.
std::string JsonMetres(double value) {
  if (!std::isfinite(value)) return "null";
  char text[32];
  std::snprintf(text, sizeof(text), "%.4f", value);
  return text;
}

int Run(const EvalStereoArgs& args) {
  auto world = SimWorld::LoadFile(args.world);
  if (!world.ok()) return std::cerr << "rover_lab eval stereo: " << world.status().message() << "\n", 2;
  auto renderer = StereoRenderer::Create(*world, DefaultSimStereoOptions());
  if (!renderer.ok()) return std::cerr << "rover_lab eval stereo: " << renderer.status().message() << "\n", 2;
  proto::PerceptionOptions options = DefaultPerceptionOptions();
  if (!args.options_file.empty()) {
    if (Status s = MergeTextProtoFile(args.options_file, options.mutable_terrain_map()); !s.ok()) {
      return std::cerr << "rover_lab eval stereo: " << s.message() << "\n", 2;
    }
  }
  if (args.level > 0) options.mutable_terrain_map()->set_final_step_px(static_cast<std::uint32_t>(args.level));
  options.set_measured_epipolar_band(args.measured_band);
  std::string calib = args.calib;
  if (calib.empty()) {
    calib = DefaultDeployDir() + "/" + (args.full_res ? "calibration/sim_stereo_512x486.yml" : options.calibration_file());
  }
  auto rig = ReadStereoRigYaml(calib);
  if (!rig.ok()) return std::cerr << "rover_lab eval stereo: " << rig.status().message() << "\n", 2;
  StereoEvalOptions eval = args.eval;
  for (const std::string& text : args.pose_texts) {
    StatusOr<Pose2> pose = ParsePoseArgument("--pose", text);
    if (!pose.ok()) return std::cerr << "rover_lab eval stereo: " << pose.status().message() << "\n", 2;
    eval.given_poses.push_back(*pose);
  }
  eval.full_resolution = args.full_res;
  StatusOr<Shard> shard = ParseShard(args.shard);
  if (!shard.ok()) return std::cerr << "rover_lab eval stereo: " << shard.status().message() << "\n", 2;
  eval.shard_index = shard->index;
  eval.shard_count = shard->count;
  if (!args.peer.empty()) {
    StatusOr<PeerStereo> peer = ParsePeerStereo(args.peer);
    if (!peer.ok()) return std::cerr << "rover_lab eval stereo: --peer: " << peer.status().message() << "\n", 2;
    eval.peer = *peer;
  }
  auto result = EvaluateStereoOnSim(*world, **renderer, *rig, options, eval);
  if (!result.ok()) return std::cerr << "rover_lab eval stereo: " << result.status().message() << "\n", 2;
  const StereoEvalResult& r = *result;
  if (args.json) {
    std::printf("{\"maps\": %d, \"points\": %zu, \"median_points_per_map\": %.0f, \"median_time_ms\": %.3f, "
                "\"median_error_m\": %s, \"median_error_at_0_5m_m\": %s, \"max_error_in_lookahead_m\": %.4f, "
                "\"bad_in_lookahead\": %zu, \"maps_with_bad\": %zu, \"bad_at_outline_in_lookahead\": %zu, "
                "\"points_in_lookahead\": %zu, "
                "\"mesh_pixels_in_lookahead\": %zu, \"mesh_pixels_off_in_lookahead\": %zu, \"rock_coverage\": %.4f, \"rock_mesh_coverage\": %.4f, "
                "\"rock_mesh_coverage_seen\": %.4f, \"rock_mesh_coverage_seen_interior\": %.4f, \"seen_interior_fraction\": %.4f, \"uncovered\": {\"unseen\": %.4f, \"outside_area\": %.4f, "
                "\"unmatched\": %.4f, \"not_interesting\": %.4f}, \"soil_fraction\": %.4f, "
                "\"calibration\": \"%s\"",
                r.maps, r.points, r.median_points_per_map, r.median_time_ms, JsonMetres(r.median_error_m).c_str(),
                JsonMetres(r.median_error_at_half_m).c_str(),
                r.max_error_in_lookahead_m, r.bad_in_lookahead, r.maps_with_bad, r.bad_at_outline_in_lookahead,
                r.points_in_lookahead,
                r.mesh_pixels_in_lookahead, r.mesh_pixels_off_in_lookahead, r.rock_coverage, r.rock_mesh_coverage,
                r.rock_mesh_coverage_seen, r.rock_mesh_coverage_seen_interior, r.seen_interior_fraction, r.uncovered_unseen,
                r.uncovered_outside_area, r.uncovered_unmatched, r.uncovered_not_interesting, r.soil_fraction,
                calib.c_str());
    if (args.per_map) {
      std::printf(", \"per_map\": [");
      for (std::size_t i = 0; i < r.per_map.size(); ++i) {
        const StereoEvalMap& m = r.per_map[i];
        std::printf("%s{\"map\": %d, \"pose\": [%.3f, %.3f, %.1f], \"points\": %zu, \"points_in_lookahead\": %zu, "
                    "\"bad_in_lookahead\": %zu, \"rock_pixels\": %zu, \"rock_mesh_covered\": %zu, "
                    "\"uncovered\": {\"unseen\": %zu, \"outside_area\": %zu, \"unmatched\": %zu, "
                    "\"not_interesting\": %zu}, \"time_ms\": %.3f}",
                    i ? ", " : "", m.index, m.pose.x_m, m.pose.y_m, RadToDeg(m.pose.yaw_rad), m.points,
                    m.points_in_lookahead,
                    m.bad_in_lookahead, m.rock_pixels, m.rock_mesh_covered, m.unseen, m.outside_area, m.unmatched,
                    m.not_interesting, m.time_ms);
      }
      std::printf("]");
    }
    std::printf("}\n");
  } else {
    std::printf("%d rendered pairs of %s, calibration %s%s\n", r.maps, args.world.c_str(), calib.c_str(),
                args.peer.empty() ? "" : (", mapped by OpenCV's " + PeerStereoName(*eval.peer)).c_str());
    std::printf("  %zu points (median %.0f a map), median pipeline time %.2f ms\n", r.points, r.median_points_per_map,
                r.median_time_ms);
    auto millimetres = [](double metres) {
      char text[32] = "no points";
      if (std::isfinite(metres)) std::snprintf(text, sizeof(text), "%.1f mm", 1000 * metres);
      return std::string(text);
    };
    std::printf("  3-D error: median %s overall, %s at 0.4-0.6 m\n", millimetres(r.median_error_m).c_str(),
                millimetres(r.median_error_at_half_m).c_str());
    std::printf("  inside %.1f m: %zu points, worst error %.1f mm, %zu over %.0f mm in %zu of the %d maps (%zu of them "
                "on a surface within a pixel: an outline placed beside itself)\n",
                eval.lookahead_m, r.points_in_lookahead, 1000 * r.max_error_in_lookahead_m, r.bad_in_lookahead, 1000 * eval.bad_error_m, r.maps_with_bad, r.maps,
                r.bad_at_outline_in_lookahead);
    // A count of a few in twenty maps says little: the sim preset's seeds 1-3 hold 1, 2 and 5
    // such points in their first 20 maps and 58, 51 and 51 in their first 200.
    if (r.maps < 200 && r.bad_in_lookahead > 0) {
      std::printf("  (counts this small vary by chance: compare options on --poses 200 or more)\n");
    }
    std::printf("  mesh inside %.1f m: %zu pixels, %.1f%% of them more than %.0f mm off the truth\n", eval.lookahead_m,
                r.mesh_pixels_in_lookahead,
                r.mesh_pixels_in_lookahead ? 100.0 * r.mesh_pixels_off_in_lookahead / r.mesh_pixels_in_lookahead : 0.0,
                1000 * eval.bad_error_m);
    std::printf("  rock pixels inside %.1f m covered: %.1f%% by points, %.1f%% by points and mesh; points on plain "
                "soil: %.1f%%\n", eval.lookahead_m, 100 * r.rock_coverage, 100 * r.rock_mesh_coverage, 100 * r.soil_fraction);
    std::printf("  of the rock pixels both cameras see whole: %.1f%% covered; uncovered: %.1f%% not seen by both, "
                "%.1f%% outside the search area, %.1f%% near an unmatched interesting point, %.1f%% never interesting\n",
                100 * r.rock_mesh_coverage_seen, 100 * r.uncovered_unseen, 100 * r.uncovered_outside_area,
                100 * r.uncovered_unmatched, 100 * r.uncovered_not_interesting);
    std::printf("  of those pixels, the %.1f%% at least half the final step inside their rock's outline: %.1f%% covered\n",
                100 * r.seen_interior_fraction, 100 * r.rock_mesh_coverage_seen_interior);
    if (args.per_map) PrintPerMapTable(r);
  }
  return 0;
}

}  // namespace

void AddEvalStereoCommand(CLI::App& eval) {
  auto args = std::make_shared<EvalStereoArgs>();
  CLI::App* cmd = eval.add_subcommand("stereo", "terrain maps of rendered pairs graded against the simulator's truth");
  cmd->add_option("--world", args->world, "World text file")->check(CLI::ExistingFile)->capture_default_str();
  cmd->add_option("--poses", args->eval.poses, "rendered poses (rock-facing, clear of rocks)")->check(CLI::PositiveNumber);
  cmd->add_option("--pose", args->pose_texts,
                  "grade this rover pose x_m,y_m,yaw_deg instead of random ones (repeatable; --poses is then ignored; "
                  "the sensor noise differs from a random pose's: use --map to grade one of those again)");
  cmd->add_option("--map", args->eval.only_map,
                  "grade only map K (from 0) of the random draw, with the same pose and sensor noise as its --per-map "
                  "row")
      ->check(CLI::Range(0, 100000))
      ->excludes("--pose");
  cmd->add_flag("--approach", args->eval.approach,
                "draw poses coming up to a rock (its edge within 0.45 m ahead, in the ground patches between the "
                "wheels), as when the rover comes to sample it");
  cmd->add_option("--seed", args->eval.seed, "seed of the poses and the sensor noise");
  cmd->add_option("--shard", args->shard, "grade only poses i with i % N == K - 1 (K/N, 1 <= K <= N)");
  cmd->add_option("--calib", args->calib, "the calibration the rover uses (default: deploy/calibration's)");
  cmd->add_option("--options", args->options_file, "TerrainMapOptions text file merged over the thesis defaults");
  cmd->add_option("--level", args->level, "final step in pixels (default 4)");
  cmd->add_flag("--measured-band", args->measured_band, "size the epipolar band from the lens's measured curve");
  cmd->add_flag("--full-res", args->full_res, "render and map 512x486 instead of 256x243");
  cmd->add_flag("--json", args->json, "print the figures as JSON");
  cmd->add_flag("--per-map", args->per_map,
                "also list every map's pose, points, bad points and rock coverage (with --json: a per_map array)");
  cmd->add_option("--dump", args->eval.dump_dir, "write an error picture of every map into this directory");
  cmd->add_option("--peer", args->peer,
                  "grade OpenCV's dense StereoBM (bm) or StereoSGBM (sgbm) on the same renders, rectified through the "
                  "calibration, instead of the terrain mapper (--options then sets only the mesh's edge cut)");
  cmd->callback([args] {
    const int code = Run(*args);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace rover
