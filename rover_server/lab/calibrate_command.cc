#include "rover_server/lab/calibrate_command.h"

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "common/camera/stereo_rig.h"
#include "common/options/options_loader.h"
#include "rover_server/calibration/stereo_calibration.h"

namespace rover {
namespace {

constexpr int kExitUsage = 2;

struct CalibrateArgs {
  std::string pattern, left, right, out, model = "radial3", options_file, mount_from;
  bool json = false, per_view = false;
  int min_views = -1;
};

Status Run(const CalibrateArgs& args) {
  StatusOr<CalibrationPattern> pattern = ParseCalibrationPattern(args.pattern);
  if (!pattern.ok()) return pattern.status();
  proto::StereoCalibrationOptions options = DefaultStereoCalibrationOptions();
  if (!args.options_file.empty()) {
    if (Status s = MergeTextProtoFile(args.options_file, &options); !s.ok()) return s;
  }
  StatusOr<proto::DistortionModel> model = ParseDistortionModel(args.model);
  if (!model.ok()) return model.status();
  options.set_model(*model);
  if (args.min_views >= 0) options.set_min_views(static_cast<std::uint32_t>(args.min_views));
  if (Status s = ValidateStereoCalibrationOptions(options); !s.ok()) return s;
  // The mount is read before minutes of detection, so a bad file fails fast.
  std::optional<Eigen::Isometry3d> mount;
  if (!args.mount_from.empty()) {
    StatusOr<StereoRig> from = ReadStereoRigYaml(args.mount_from);
    if (!from.ok()) return from.status();
    mount = from->T_rover_leftcam;
  }

  StatusOr<std::vector<StereoViewFiles>> files = PairImageFiles(args.left, args.right);
  if (!files.ok()) return files.status();
  if (files->size() < options.min_views()) {
    return Status::Error(args.left + ": " + std::to_string(files->size()) + " image pairs, fewer than the " +
                         std::to_string(options.min_views()) + " views a calibration needs");
  }
  cv::Size size;
  StatusOr<std::vector<StereoViewDetection>> views = DetectStereoViews(*files, *pattern, options, &size);
  if (!views.ok()) return views.status();
  StatusOr<StereoCalibrationResult> result = CalibrateStereo(*views, *pattern, size, options);
  if (!result.ok()) return Status::Error(args.left + ": " + result.status().message());
  if (mount) result.value().rig.T_rover_leftcam = *mount;
  if (Status s = WriteStereoCalibration(*result, args.out); !s.ok()) return s;

  if (args.json) {
    std::cout << StereoCalibrationJson(*result, args.out);
    return Status::Ok();
  }
  std::printf("rms reprojection error %.4f px (left %.4f, right %.4f alone); epipolar error %.4f px rms, %.3f max\n",
              result->rms_px, result->left_rms_px, result->right_rms_px, result->epipolar_error_px,
              result->epipolar_max_px);
  std::printf("%d views used, %d rejected; baseline %.4f m; correlator band needs %.2f px; wrote %s\n",
              result->views_used, result->views_rejected, result->rig.baseline_m(), result->chord_band_px,
              args.out.c_str());
  for (const StereoViewReport& v : result->views) {
    if (v.used && args.per_view) {
      std::printf("  %s: left %.3f right %.3f px, epipolar %.3f px\n", v.files.left_path.c_str(), v.left_rms_px,
                  v.right_rms_px, v.epipolar_rms_px);
    } else if (!v.used) {
      std::printf("  rejected %s: %s\n", v.files.left_path.c_str(), v.rejected_because.c_str());
    }
  }
  return Status::Ok();
}

}  // namespace

void AddCalibrateCommand(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand("calibrate", "stereo calibration from target image pairs (thesis 4.2)");
  cmd->add_option("--pattern", args->pattern, "chessboard:COLSxROWS:SQUARE_M (inner corners) or dots:COLSxROWS:SPACING_M")
      ->required();
  cmd->add_option("--left", args->left, "glob of the left images (quote it), paired with --right in sorted order")
      ->required();
  cmd->add_option("--right", args->right, "glob of the right images")->required();
  cmd->add_option("--out", args->out, "calibration to write (OpenCV YAML: M1 D1 M2 D2 R T E F ...)")->required();
  cmd->add_option("--model", args->model, "lens model: radial3 (k1 k2 k3 p1 p2, wide lenses), radial2, rational")
      ->capture_default_str();
  cmd->add_option("--options", args->options_file, "StereoCalibrationOptions text file over the defaults");
  cmd->add_option("--min-views", args->min_views, "fewest usable pairs (default 5)");
  cmd->add_option("--mount-from", args->mount_from,
                  "copy T_rover_leftcam (the camera mount on the rover) from this calibration file");
  cmd->add_flag("--json", args->json, "print {rms_px, epipolar_error_px, views_used, views_rejected, ...} as JSON");
  cmd->add_flag("--per-view", args->per_view, "also print each used view's errors");
  cmd->callback([args] {
    if (Status s = Run(*args); !s.ok()) {
      std::cerr << "rover_lab calibrate: " << s.message() << "\n";
      throw CLI::RuntimeError(kExitUsage);
    }
  });
}

}  // namespace rover
