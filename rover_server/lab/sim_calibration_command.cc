#include "rover_server/lab/sim_calibration_command.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <string>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/camera/stereo_rig.h"
#include "common/geometry/pose2.h"
#include "common/options/options_loader.h"
#include "rover_server/calibration/calibration_pattern.h"
#include "rover_server/sim/calibration_targets.h"
#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/sim_sky_camera.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

constexpr int kExitUsage = 2;

Status MakeOutDir(const std::string& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error || !std::filesystem::is_directory(dir)) return Status::Error("--out " + dir + ": cannot create the directory");
  return Status::Ok();
}

Status Write(const std::string& path, const cv::Mat& image) {
  try {
    if (cv::imwrite(path, image)) return Status::Ok();
  } catch (const cv::Exception&) {
  }
  return Status::Error("cannot write " + path);
}

struct ViewsArgs {
  std::string out, pattern = "chessboard:9x6:0.04", stereo_options;
  int count = 34;
  bool full_res = false;
  std::uint64_t seed = 1;
  double min_distance_m = 0.3, max_distance_m = 0.45;
};

Status RunViews(const ViewsArgs& args) {
  StatusOr<CalibrationPattern> pattern = ParseCalibrationPattern(args.pattern);
  if (!pattern.ok()) return pattern.status();
  if (args.count < 1 || args.count > 500) return Status::Error("--count must be in [1, 500]");
  if (!(args.min_distance_m > 0.05 && args.max_distance_m >= args.min_distance_m)) {
    return Status::Error("--min-distance-m and --max-distance-m must satisfy 0.05 < min <= max");
  }
  proto::SimStereoOptions options = DefaultSimStereoOptions();
  if (!args.stereo_options.empty()) {
    if (Status s = MergeTextProtoFile(args.stereo_options, &options); !s.ok()) return s;
  }
  if (Status s = ValidateSimStereoOptions(options); !s.ok()) return s;
  StatusOr<StereoRig> full = MakeSimStereoRig(options);
  if (!full.ok()) return full.status();
  const StereoRig rig = args.full_res ? *full : full->Scaled(1.0 / options.subsample());
  if (Status s = MakeOutDir(args.out); !s.ok()) return s;

  std::vector<Eigen::Vector3d> points;
  ChessboardTarget board;
  DotGridTarget dots;
  if (pattern->kind == CalibrationPattern::Kind::kChessboard) {
    board.inner_cols = pattern->cols;
    board.inner_rows = pattern->rows;
    board.square_m = pattern->spacing_m;
    board.margin_m = pattern->spacing_m;
    points = ChessboardCornersTarget(board);
  } else {
    dots.cols = pattern->cols;
    dots.rows = pattern->rows;
    dots.spacing_m = pattern->spacing_m;
    dots.dot_diameter_m = 0.4 * pattern->spacing_m;
    dots.margin_m = 0.75 * pattern->spacing_m;
    points = DotCentersTarget(dots);
  }
  TargetPoseSpread spread;
  spread.min_distance_m = args.min_distance_m;
  spread.max_distance_m = args.max_distance_m;
  const std::vector<Eigen::Isometry3d> poses = SpreadTargetPoses(rig, points, args.count, args.seed, spread);
  if (static_cast<int>(poses.size()) < args.count) {
    return Status::Error("only " + std::to_string(poses.size()) + " target positions keep the whole " +
                         pattern->ToString() + " pattern in both images; use a smaller pattern or other distances");
  }
  const StereoTargetRenderer renderer(rig);
  cv::FileStorage truth(args.out + "/target_poses.yml", cv::FileStorage::WRITE);
  if (!truth.isOpened()) return Status::Error("cannot write " + args.out + "/target_poses.yml");
  truth << "pattern" << pattern->ToString() << "poses" << "[";
  for (std::size_t k = 0; k < poses.size(); ++k) {
    TargetViewOptions view_options;
    view_options.noise_seed = args.seed * 1000 + k;
    const StereoTargetView view = pattern->kind == CalibrationPattern::Kind::kChessboard
                                      ? renderer.Render(board, poses[k], view_options)
                                      : renderer.Render(dots, poses[k], view_options);
    char name[32];
    std::snprintf(name, sizeof(name), "%02zu.png", k);
    if (Status s = Write(args.out + "/left_" + name, view.left); !s.ok()) return s;
    if (Status s = Write(args.out + "/right_" + name, view.right); !s.ok()) return s;
    cv::Mat m;
    cv::eigen2cv(Eigen::Matrix4d(poses[k].matrix()), m);
    truth << m;
  }
  truth << "]";
  truth.release();
  if (Status s = WriteStereoRigYaml(rig, args.out + "/true_rig.yml"); !s.ok()) return s;
  std::printf("rendered %zu %s views at %dx%d into %s\n", poses.size(), pattern->ToString().c_str(), rig.left.width(),
              rig.left.height(), args.out.c_str());
  return Status::Ok();
}

struct SkyViewsArgs {
  std::string world, out, sky_options;
  double spacing_m = 0.8, margin_m = 0.4;
  std::uint64_t seed = 1;
};

Status RunSkyViews(const SkyViewsArgs& args) {
  // The bare yard: the lab calibrates before the rocks go in. Relief, pits and soils stay.
  proto::World spec;
  if (Status s = MergeTextProtoFile(args.world, &spec); !s.ok()) return s;
  spec.clear_rocks();
  spec.mutable_random()->set_obstacle_rocks_per_m2(0.0);
  spec.mutable_random()->set_sample_rocks_per_m2(0.0);
  spec.clear_goals();
  StatusOr<SimWorld> world = SimWorld::FromProto(spec);
  if (!world.ok()) return Status::Error(args.world + ": " + world.status().message());
  proto::SimSkyCameraOptions options = DefaultSimSkyCameraOptions();
  if (!args.sky_options.empty()) {
    if (Status s = MergeTextProtoFile(args.sky_options, &options); !s.ok()) return s;
  }
  if (!(args.spacing_m >= 0.2) || !(args.margin_m >= 0.0)) {
    return Status::Error("--spacing-m must be >= 0.2 and --margin-m >= 0");
  }
  if (Status s = MakeOutDir(args.out); !s.ok()) return s;
  auto scene = std::make_shared<RenderScene>(*world);
  StatusOr<std::unique_ptr<SimSkyCamera>> sky = SimSkyCamera::Create(*world, scene, options, nullptr);
  if (!sky.ok()) return sky.status();
  std::ofstream list(args.out + "/mats.txt");
  if (!list) return Status::Error("cannot write " + args.out + "/mats.txt");
  list << "# image x_m y_m yaw_deg: where the mat's centre was laid and its row direction\n";
  // Mats on a grid over the yard, each nudged and turned a little, as laid by hand.
  std::mt19937_64 rng(args.seed);
  std::uniform_real_distribution<double> nudge(-0.05, 0.05), turn(-12.0, 12.0);
  int k = 0;
  for (double y = args.margin_m; y <= world->size_y_m() - args.margin_m + 1e-9; y += args.spacing_m) {
    for (double x = args.margin_m; x <= world->size_x_m() - args.margin_m + 1e-9; x += args.spacing_m) {
      FloorDotMat mat;
      mat.T_world_mat = {x + nudge(rng), y + nudge(rng), DegToRad(turn(rng))};
      char name[32];
      std::snprintf(name, sizeof(name), "sky_%03d.png", k++);
      if (Status s = Write(args.out + "/" + name, RenderSkyCalibrationView(**sky, mat, args.seed * 7919 + k)); !s.ok()) {
        return s;
      }
      char line[128];
      std::snprintf(line, sizeof(line), "%s %.4f %.4f %.3f\n", name, mat.T_world_mat.x_m, mat.T_world_mat.y_m,
                    RadToDeg(mat.T_world_mat.yaw_rad));
      list << line;
    }
  }
  std::printf("rendered %d floor-mat views of %s into %s\n", k, spec.name().c_str(), args.out.c_str());
  return list ? Status::Ok() : Status::Error("cannot write " + args.out + "/mats.txt");
}

}  // namespace

void AddSimCalibrationCommands(CLI::App& sim) {
  auto views = std::make_shared<ViewsArgs>();
  CLI::App* cmd = sim.add_subcommand("calibration-views", "render a calibration target in front of the navigation pair");
  cmd->add_option("--out", views->out, "directory for left_NN.png right_NN.png true_rig.yml target_poses.yml")
      ->required();
  cmd->add_option("--pattern", views->pattern, "chessboard:COLSxROWS:SQUARE_M or dots:COLSxROWS:SPACING_M")
      ->capture_default_str();
  cmd->add_option("--count", views->count, "number of target positions (thesis: 34)")->capture_default_str();
  cmd->add_flag("--full-res", views->full_res, "render 512x486 instead of 256x243");
  cmd->add_option("--seed", views->seed, "positions and noise seed")->capture_default_str();
  cmd->add_option("--min-distance-m", views->min_distance_m, "nearest target centre")->capture_default_str();
  cmd->add_option("--max-distance-m", views->max_distance_m, "farthest target centre")->capture_default_str();
  cmd->add_option("--stereo-options", views->stereo_options, "SimStereoOptions text file over the defaults");
  cmd->callback([views] {
    if (Status s = RunViews(*views); !s.ok()) {
      std::cerr << "rover_lab sim calibration-views: " << s.message() << "\n";
      throw CLI::RuntimeError(kExitUsage);
    }
  });

  auto sky = std::make_shared<SkyViewsArgs>();
  CLI::App* sky_cmd = sim.add_subcommand("sky-views", "render the sky camera's floor-mat calibration views");
  sky_cmd->add_option("--world", sky->world, "World text file; its rocks are left out")->required();
  sky_cmd->add_option("--out", sky->out, "directory for sky_NNN.png and mats.txt")->required();
  sky_cmd->add_option("--spacing-m", sky->spacing_m, "distance between mat positions")->capture_default_str();
  sky_cmd->add_option("--margin-m", sky->margin_m, "first mat centre from the yard's edge")->capture_default_str();
  sky_cmd->add_option("--seed", sky->seed, "placement and noise seed")->capture_default_str();
  sky_cmd->add_option("--sky-options", sky->sky_options, "SimSkyCameraOptions text file over the defaults");
  sky_cmd->callback([sky] {
    if (Status s = RunSkyViews(*sky); !s.ok()) {
      std::cerr << "rover_lab sim sky-views: " << s.message() << "\n";
      throw CLI::RuntimeError(kExitUsage);
    }
  });
}

}  // namespace rover
