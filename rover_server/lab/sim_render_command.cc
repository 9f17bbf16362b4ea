#include "rover_server/lab/sim_render_command.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/camera/stereo_rig.h"
#include "common/geometry/pose2.h"
#include "common/options/options_loader.h"
#include "rover_server/lab/pose_argument.h"
#include "rover_server/sim/calibration_targets.h"
#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/sim_sky_camera.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

struct SimRenderArgs {
  std::string world_path;
  std::string pose;
  std::string out_dir;
  bool full_res = false;
  std::uint64_t seed = 1;
  std::string stereo_options_path;
  std::string sky_options_path;
  bool json = false;
  bool chessboard = false;
  bool pose_given = false;  // --pose "" is a malformed pose, not the start pose
};

Status WriteImage(const std::string& path, const cv::Mat& image) {
  try {
    if (!cv::imwrite(path, image)) return Status::Error("cannot write " + path);
  } catch (const cv::Exception& e) {
    return Status::Error("cannot write " + path + ": " + e.what());
  }
  return Status::Ok();
}

Status Run(const SimRenderArgs& args) {
  StatusOr<SimWorld> world = SimWorld::LoadFile(args.world_path);
  if (!world.ok()) return world.status();
  Pose2 pose = world->start_pose();
  if (args.pose_given) {
    StatusOr<Pose2> parsed = ParsePoseArgument("--pose", args.pose);
    if (!parsed.ok()) return parsed.status();
    pose = *parsed;
  }
  proto::SimStereoOptions stereo_options = DefaultSimStereoOptions();
  if (!args.stereo_options_path.empty()) {
    if (Status s = MergeTextProtoFile(args.stereo_options_path, &stereo_options); !s.ok()) return s;
  }
  proto::SimSkyCameraOptions sky_options = DefaultSimSkyCameraOptions();
  if (!args.sky_options_path.empty()) {
    if (Status s = MergeTextProtoFile(args.sky_options_path, &sky_options); !s.ok()) return s;
  }
  if (Status s = ValidateSimStereoOptions(stereo_options); !s.ok()) return s;
  if (Status s = ValidateSimSkyCameraOptions(sky_options); !s.ok()) return s;

  std::error_code error;
  std::filesystem::create_directories(args.out_dir, error);
  if (error || !std::filesystem::is_directory(args.out_dir)) {
    return Status::Error("--out " + args.out_dir + ": cannot create the directory" +
                         (error ? " (" + error.message() + ")" : ""));
  }
  // Probe writability before minutes of nothing: imwrite's own failure says little.
  const std::string probe = args.out_dir + "/.rover_lab_write_test";
  if (std::FILE* f = std::fopen(probe.c_str(), "w")) {
    std::fclose(f);
    std::remove(probe.c_str());
  } else {
    return Status::Error("--out " + args.out_dir + ": the directory is not writable");
  }

  auto scene = std::make_shared<RenderScene>(*world);
  StatusOr<std::unique_ptr<StereoRenderer>> renderer = StereoRenderer::Create(scene, stereo_options);
  if (!renderer.ok()) return renderer.status();
  const StereoResolution resolution = args.full_res ? StereoResolution::kFull : StereoResolution::kSubsampled;
  const Eigen::Isometry3d T_world_rover = PoseOnTerrain(*world, pose);
  const StereoRender render = (*renderer)->Render(T_world_rover, resolution, args.seed);

  const std::string dir = args.out_dir + "/";
  if (Status s = WriteImage(dir + "left.png", render.left.image); !s.ok()) return s;
  if (Status s = WriteImage(dir + "right.png", render.right.image); !s.ok()) return s;
  cv::Mat depth_mm(render.left.points_cam_m.size(), CV_16UC1);
  cv::Mat ids(render.left.id.size(), CV_16UC1);
  for (int v = 0; v < depth_mm.rows; ++v) {
    for (int u = 0; u < depth_mm.cols; ++u) {
      const float z = render.left.points_cam_m.at<cv::Vec3f>(v, u)[2];
      depth_mm.at<std::uint16_t>(v, u) =
          std::isfinite(z) && z > 0.0f ? static_cast<std::uint16_t>(std::min(65535.0f, std::round(z * 1000.0f))) : 0;
      ids.at<std::uint16_t>(v, u) =
          static_cast<std::uint16_t>(std::clamp(render.left.id.at<std::int32_t>(v, u), 0, 65535));
    }
  }
  if (Status s = WriteImage(dir + "left_depth.png", depth_mm); !s.ok()) return s;
  // For people: log range from 0.2 m (red) to 8 m (blue), sky black.
  cv::Mat depth_8u(depth_mm.size(), CV_8UC1);
  for (int v = 0; v < depth_mm.rows; ++v) {
    for (int u = 0; u < depth_mm.cols; ++u) {
      const float z = render.left.points_cam_m.at<cv::Vec3f>(v, u)[2];
      const double k = std::isfinite(z) && z > 0.0f ? std::log(z / 0.2) / std::log(8.0 / 0.2) : 1.0;
      depth_8u.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(255.0 * (1.0 - std::clamp(k, 0.0, 1.0)));
    }
  }
  cv::Mat depth_color;
  cv::applyColorMap(depth_8u, depth_color, cv::COLORMAP_TURBO);
  depth_color.setTo(cv::Scalar(0, 0, 0), render.left.id == kSkyId);
  if (Status s = WriteImage(dir + "left_depth_color.png", depth_color); !s.ok()) return s;
  if (Status s = WriteImage(dir + "left_ids.png", ids); !s.ok()) return s;
  try {
    cv::FileStorage fs(dir + "left_points.yml", cv::FileStorage::WRITE);
    if (!fs.isOpened()) return Status::Error("cannot write " + dir + "left_points.yml");
    fs << "frame"
       << "left camera: x right, y down, z forward; metres; NaN = sky";
    fs << "points_cam_m" << render.left.points_cam_m;
  } catch (const cv::Exception& e) {
    return Status::Error("cannot write " + dir + "left_points.yml: " + e.what());
  }
  if (Status s = WriteStereoRigYaml((*renderer)->rig(resolution), dir + "calibration.yml"); !s.ok()) return s;

  if (args.chessboard) {
    // A 9 x 6 board of 4 cm squares held 0.45 m in front of the left camera, turned a little.
    ChessboardTarget board;
    board.square_m = 0.04;
    Eigen::Isometry3d T_leftcam_board = Eigen::Isometry3d::Identity();
    T_leftcam_board.linear() =
        (Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-0.25, Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()))
            .toRotationMatrix();
    const Eigen::Vector3d centre(0.5 * (board.inner_cols - 1) * board.square_m,
                                 0.5 * (board.inner_rows - 1) * board.square_m, 0.0);
    T_leftcam_board.translation() = Eigen::Vector3d(0.03, 0.02, 0.45) - T_leftcam_board.linear() * centre;
    TargetViewOptions options;
    options.noise_seed = args.seed;
    const StereoTargetView view =
        StereoTargetRenderer((*renderer)->rig(resolution)).Render(board, T_leftcam_board, options);
    if (Status s = WriteImage(dir + "chessboard_left.png", view.left); !s.ok()) return s;
    if (Status s = WriteImage(dir + "chessboard_right.png", view.right); !s.ok()) return s;
  }

  StatusOr<std::unique_ptr<SimSkyCamera>> sky =
      SimSkyCamera::Create(*world, scene, sky_options, [pose]() -> std::optional<Pose2> { return pose; });
  if (!sky.ok()) return sky.status();
  StatusOr<cv::Mat> sky_image = (*sky)->Capture();
  if (!sky_image.ok()) return sky_image.status();
  if (Status s = WriteImage(dir + "sky.png", *sky_image); !s.ok()) return s;

  const Eigen::Vector3d t = T_world_rover.translation();
  const Eigen::Vector3d ypr = T_world_rover.linear().eulerAngles(2, 1, 0);
  char summary[512];
  if (args.json) {
    std::snprintf(summary, sizeof(summary),
                  "{\"world\": \"%s\", \"resolution\": [%d, %d], \"rover_xyz_m\": [%.4f, %.4f, %.4f], "
                  "\"rover_yaw_pitch_roll_deg\": [%.3f, %.3f, %.3f], \"gain_left\": %.2f, \"gain_right\": %.2f, "
                  "\"out\": \"%s\"}\n",
                  world->spec().name().c_str(), render.left.image.cols, render.left.image.rows, t.x(), t.y(), t.z(),
                  RadToDeg(ypr[0]), RadToDeg(ypr[1]), RadToDeg(ypr[2]), render.left.gain, render.right.gain,
                  args.out_dir.c_str());
  } else {
    std::snprintf(summary, sizeof(summary),
                  "rendered %s at x=%.3f y=%.3f z=%.4f m, yaw/pitch/roll %.2f/%.2f/%.2f deg, %dx%d, into %s\n",
                  world->spec().name().c_str(), t.x(), t.y(), t.z(), RadToDeg(ypr[0]), RadToDeg(ypr[1]),
                  RadToDeg(ypr[2]), render.left.image.cols, render.left.image.rows, args.out_dir.c_str());
  }
  std::cout << summary;
  return Status::Ok();
}

}  // namespace

void AddSimRenderCommand(CLI::App& app) {
  auto* sim = app.add_subcommand("sim", "the simulated Mars yard");
  sim->require_subcommand(1);
  auto args = std::make_shared<SimRenderArgs>();
  auto* render = sim->add_subcommand("render", "render the simulated cameras' view at a pose, with its truth");
  render->add_option("--world", args->world_path, "World text file (deploy/worlds/*.textproto)")->required();
  CLI::Option* pose =
      render->add_option("--pose", args->pose, "rover pose x_m,y_m,yaw_deg (default: the world's start pose)");
  render->add_option("--out", args->out_dir, "directory to write the images into (created if missing)")->required();
  render->add_flag("--full-res", args->full_res, "render the full 512x486 images instead of 256x243");
  render->add_option("--seed", args->seed, "sensor noise seed")->capture_default_str();
  render->add_option("--stereo-options", args->stereo_options_path, "SimStereoOptions text file over the defaults");
  render->add_option("--sky-options", args->sky_options_path, "SimSkyCameraOptions text file over the defaults");
  render->add_flag("--json", args->json, "print the summary as JSON");
  render->add_flag("--chessboard", args->chessboard,
                   "also write chessboard_left.png / chessboard_right.png: a calibration board in view");
  render->callback([args, pose] {
    args->pose_given = pose->count() > 0;
    if (Status s = Run(*args); !s.ok()) {
      std::cerr << "rover_lab sim render: " << s.message() << "\n";
      throw CLI::RuntimeError(2);
    }
  });
}

}  // namespace rover
