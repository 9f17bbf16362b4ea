#include "rover_server/lab/sky_command.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/geometry/pose2.h"
#include "common/options/options_loader.h"
#include "rover_server/calibration/stereo_calibration.h"
#include "rover_server/lab/pose_argument.h"
#include "rover_server/ground_truth/cross_locator.h"
#include "rover_server/ground_truth/sky_calibration.h"

namespace rover {
namespace {

constexpr int kExitUsage = 2;

struct CalibrateArgs {
  std::string views, out, options_file;
  double camera_height_m = -1.0;
  int degree = -1;
  bool json = false;
};

Status RunCalibrate(const CalibrateArgs& args) {
  proto::SkyCalibrationOptions options = DefaultSkyCalibrationOptions();
  if (!args.options_file.empty()) {
    if (Status s = MergeTextProtoFile(args.options_file, &options); !s.ok()) return s;
  }
  if (args.camera_height_m > 0) options.set_camera_height_m(args.camera_height_m);
  if (args.degree > 0) options.set_fine_degree(static_cast<std::uint32_t>(args.degree));
  if (Status s = ValidateSkyCalibrationOptions(options); !s.ok()) return s;
  StatusOr<std::vector<MatPlacement>> placements = ReadMatPlacements(args.views);
  if (!placements.ok()) return placements.status();
  std::vector<std::string> skipped;
  StatusOr<proto::SkyCameraCalibration> calibration = CalibrateSkyCamera(*placements, options, &skipped);
  if (!calibration.ok()) return Status::Error(args.views + ": " + calibration.status().message());
  if (Status s = WriteSkyCalibration(*calibration, args.out); !s.ok()) return s;
  const proto::SkyCameraCalibration& c = *calibration;
  if (args.json) {
    std::printf("{\"views\": %u, \"views_skipped\": %zu, \"dots\": %u, \"cubic_rms_m\": %.5f, \"cubic_max_m\": %.5f, "
                "\"cubic_rms_px\": %.4f, \"fine_degree\": %u, \"fine_rms_m\": %.5f, \"fine_max_m\": %.5f, "
                "\"fine_rms_px\": %.4f, \"nadir_xy_m\": [%.4f, %.4f], \"out\": \"%s\"}\n",
                c.views(), skipped.size(), c.dots(), c.cubic_rms_m(), c.cubic_max_m(), c.cubic_rms_px(),
                c.fine_degree(), c.fine_rms_m(), c.fine_max_m(), c.fine_rms_px(), c.nadir_x_m(), c.nadir_y_m(),
                args.out.c_str());
  } else {
    std::printf("%u views, %u dots: cubics (thesis) %.4f m rms, %.4f m max (%.3f px rms); degree-%u fit %.4f m rms, "
                "%.4f m max (%.3f px rms); nadir %.3f, %.3f m; wrote %s\n",
                c.views(), c.dots(), c.cubic_rms_m(), c.cubic_max_m(), c.cubic_rms_px(), c.fine_degree(),
                c.fine_rms_m(), c.fine_max_m(), c.fine_rms_px(), c.nadir_x_m(), c.nadir_y_m(), args.out.c_str());
    for (const std::string& s : skipped) std::printf("  skipped %s\n", s.c_str());
  }
  return Status::Ok();
}

struct LocateArgs {
  std::string calib, image, seed, estimate, overlay_out, options_file;
  bool json = false;
};

Status RunLocate(const LocateArgs& args) {
  StatusOr<proto::SkyCameraCalibration> calibration = ReadSkyCalibration(args.calib);
  if (!calibration.ok()) return calibration.status();
  proto::CrossLocatorOptions options = DefaultCrossLocatorOptions();
  if (!args.options_file.empty()) {
    if (Status s = MergeTextProtoFile(args.options_file, &options); !s.ok()) return s;
  }
  StatusOr<Pose2> seed = ParsePoseArgument("--seed", args.seed);
  if (!seed.ok()) return seed.status();
  std::optional<Pose2> estimate = *seed;
  if (!args.estimate.empty()) {
    StatusOr<Pose2> parsed = ParsePoseArgument("--estimate", args.estimate);
    if (!parsed.ok()) return parsed.status();
    estimate = *parsed;
  }
  const cv::Mat image = cv::imread(args.image, cv::IMREAD_GRAYSCALE);
  if (image.empty()) return Status::Error(args.image + ": cannot read the image");
  StatusOr<RoverFix> fix = LocateRover(image, *calibration, *seed, options);
  if (!fix.ok()) return Status::Error(args.image + ": " + fix.status().message());
  if (!args.overlay_out.empty()) {
    const cv::Mat overlay = DrawSkyOverlay(image, *calibration, estimate, fix->pose, options.cross_height_m());
    if (Status s = WriteAtomically(args.overlay_out,
                                   [&](const std::string& tmp) {
                                     return cv::imwrite(tmp, overlay) ? Status::Ok()
                                                                      : Status::Error("cannot write " + args.overlay_out);
                                   });
        !s.ok()) {
      return s;
    }
  }
  const double error_m = std::hypot(fix->pose.x_m - estimate->x_m, fix->pose.y_m - estimate->y_m);
  if (args.json) {
    std::printf("{\"x_m\": %.4f, \"y_m\": %.4f, \"yaw_deg\": %.3f, \"score\": %.4f, \"cross_pixel\": [%.2f, %.2f], "
                "\"estimate_error_m\": %.4f}\n",
                fix->pose.x_m, fix->pose.y_m, RadToDeg(fix->pose.yaw_rad), fix->score, fix->cross_pixel.x(),
                fix->cross_pixel.y(), error_m);
  } else {
    std::printf("ground truth x=%.4f y=%.4f m yaw=%.2f deg (correlation %.3f, cross at pixel %.2f, %.2f); the "
                "estimate is %.4f m off\n",
                fix->pose.x_m, fix->pose.y_m, RadToDeg(fix->pose.yaw_rad), fix->score, fix->cross_pixel.x(),
                fix->cross_pixel.y(), error_m);
  }
  return Status::Ok();
}

}  // namespace

void AddSkyCommand(CLI::App& app) {
  CLI::App* sky = app.add_subcommand("sky", "the sky camera's ground truth (thesis 4.3)");
  sky->require_subcommand(1);
  auto cal = std::make_shared<CalibrateArgs>();
  CLI::App* c = sky->add_subcommand("calibrate", "fit pixel <-> yard polynomials to floor-mat views");
  c->add_option("--views", cal->views, "list of 'image x_m y_m yaw_deg' lines (the mat's placements)")->required();
  c->add_option("--out", cal->out, "calibration to write (SkyCameraCalibration text proto)")->required();
  c->add_option("--camera-height-m", cal->camera_height_m, "the lens above the floor, measured (default 3.5)");
  c->add_option("--degree", cal->degree, "degree of the fine model (3-9, default 7)");
  c->add_option("--options", cal->options_file, "SkyCalibrationOptions text file over the defaults");
  c->add_flag("--json", cal->json, "print the fit as JSON");
  c->callback([cal] {
    if (Status s = RunCalibrate(*cal); !s.ok()) {
      std::cerr << "rover_lab sky calibrate: " << s.message() << "\n";
      throw CLI::RuntimeError(kExitUsage);
    }
  });
  auto loc = std::make_shared<LocateArgs>();
  CLI::App* l = sky->add_subcommand("locate", "the rover's ground-truth pose from the white cross");
  l->add_option("--calib", loc->calib, "sky calibration (rover_lab sky calibrate)")->required();
  l->add_option("--image", loc->image, "sky-camera image")->required();
  l->add_option("--seed", loc->seed, "where to search: the state estimate x_m,y_m,yaw_deg")->required();
  l->add_option("--estimate", loc->estimate, "the estimate to overlay and compare (default: the seed)");
  l->add_option("--overlay-out", loc->overlay_out, "PNG: the image with the estimate (blue) and the truth (white)");
  l->add_option("--options", loc->options_file, "CrossLocatorOptions text file over the defaults");
  l->add_flag("--json", loc->json, "print {x_m, y_m, yaw_deg, score, ...} as JSON");
  l->callback([loc] {
    if (Status s = RunLocate(*loc); !s.ok()) {
      std::cerr << "rover_lab sky locate: " << s.message() << "\n";
      throw CLI::RuntimeError(kExitUsage);
    }
  });
}

}  // namespace rover
