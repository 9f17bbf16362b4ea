#include "rover_server/lab/stereo_command.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/options/options_loader.h"
#include "common/camera/stereo_rig.h"
#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/perception/terrain_mapper.h"
#include "rover_server/perception/terrain_mesh.h"

namespace rover {
namespace {

constexpr int kExitUsage = 2;

struct StereoArgs {
  std::string left, right, calib, disparity_out, cloud_out, mesh_out, options_file, truth, truth_mask, error_map_out,
      overlay_out;
  bool rectified = false, json = false, lr_check = false, measured_band = false;
  int level = 0;
  double danger_disparity = 0.0, max_disparity = -1.0, min_disparity = -1.0, interest_threshold = -1.0;
  double focal_px = 0.0, baseline_m = 0.0, truth_scale = 1.0, refine_radius = -1.0, uniqueness = -1.0;
  int repeat = 1;
};

cv::Mat ReadGray(const std::string& path, std::string* error) {
  cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (image.empty()) {
    *error = path + ": cannot read the image (missing, or not a format OpenCV reads)";
    return {};
  }
  if (image.depth() != CV_8U) {
    *error = path + ": not an 8-bit image (depth " + std::to_string(image.depth()) + ")";
    return {};
  }
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2GRAY);
  return image;
}

// The pixel a map point is drawn and graded at: its nearest, since points placed at their
// texture's centroid sit between pixel centres.
cv::Point PixelOf(const TerrainPoint& p) {
  return {static_cast<int>(std::lround(p.u)), static_cast<int>(std::lround(p.v))};
}

// KITTI-style disparity PNG: uint16, disparity * 256, 0 where there is no point.
cv::Mat DisparityImage(const TerrainMap& map) {
  cv::Mat out(map.height, map.width, CV_16UC1, cv::Scalar(0));
  for (const TerrainPoint& p : map.points) {
    const double d = p.disparity();
    if (!(d > 0.0)) continue;
    out.at<std::uint16_t>(PixelOf(p)) =
        static_cast<std::uint16_t>(std::min(65535.0, std::round(d * 256.0)));
  }
  return out;
}

bool WriteCloud(const TerrainMap& map, const std::string& path) {
  std::ofstream out(path);
  if (!out) return false;
  std::size_t n = 0;
  for (const auto& p : map.points) n += p.has_xyz;
  out << "ply\nformat ascii 1.0\ncomment rover_lab stereo: left camera frame, metres\n"
      << "element vertex " << n << "\nproperty float x\nproperty float y\nproperty float z\n"
      << "property float score\nproperty float range_sigma\nend_header\n";
  for (const auto& p : map.points) {
    if (!p.has_xyz) continue;
    out << p.p_left_m.x() << ' ' << p.p_left_m.y() << ' ' << p.p_left_m.z() << ' ' << p.score << ' '
        << p.range_sigma_m << '\n';
  }
  return static_cast<bool>(out);
}

// PLY mesh: vertices in the left camera frame (metres) when the map is metric, else in
// (column, row, disparity) so the surface is still viewable.
bool WriteMesh(const TerrainMap& map, const TerrainMesh& mesh, const std::string& path) {
  std::ofstream out(path);
  if (!out) return false;
  out << "ply\nformat ascii 1.0\ncomment rover_lab stereo: Delaunay in the image plane, long edges cut\n"
      << "element vertex " << mesh.vertices.size() << "\nproperty float x\nproperty float y\nproperty float z\n"
      << "element face " << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (int index : mesh.vertices) {
    const TerrainPoint& p = map.points[index];
    if (p.has_xyz) {
      out << p.p_left_m.x() << ' ' << p.p_left_m.y() << ' ' << p.p_left_m.z() << '\n';
    } else {
      out << p.u << ' ' << p.v << ' ' << p.disparity() << '\n';
    }
  }
  for (const auto& t : mesh.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  return static_cast<bool>(out);
}

struct TruthReport {
  int with_truth = 0, bad = 0;
  std::map<int, std::pair<int, int>> by_step;  // step_px -> (with truth, bad)
};

TruthReport CompareWithTruth(const TerrainMap& map, const cv::Mat& truth, double scale, const cv::Mat& mask) {
  TruthReport r;
  for (const TerrainPoint& p : map.points) {
    const int u = PixelOf(p).x, v = PixelOf(p).y;
    const double gt = truth.at<std::uint16_t>(v, u) / scale;
    if (gt <= 0.0) continue;
    if (!mask.empty() && mask.at<unsigned char>(v, u) == 0) continue;
    ++r.with_truth;
    const bool bad = std::abs(p.disparity() - gt) > 1.0;
    r.bad += bad;
    auto& level = r.by_step[p.step_px];
    ++level.first;
    level.second += bad;
  }
  return r;
}

int Run(const StereoArgs& args) {
  std::string error;
  const cv::Mat left = ReadGray(args.left, &error);
  if (left.empty()) return std::cerr << "rover_lab stereo: " << error << "\n", kExitUsage;
  const cv::Mat right = ReadGray(args.right, &error);
  if (right.empty()) return std::cerr << "rover_lab stereo: " << error << "\n", kExitUsage;
  if (left.size() != right.size()) {
    std::cerr << "rover_lab stereo: " << args.left << " is " << left.cols << "x" << left.rows << " but "
              << args.right << " is " << right.cols << "x" << right.rows << "\n";
    return kExitUsage;
  }

  proto::TerrainMapOptions options = args.rectified ? RectifiedPairOptions() : DefaultTerrainMapOptions();
  if (!args.options_file.empty()) {
    if (Status s = MergeTextProtoFile(args.options_file, &options); !s.ok()) {
      return std::cerr << "rover_lab stereo: " << s.message() << "\n", kExitUsage;
    }
  }
  if (args.level > 0) options.set_final_step_px(static_cast<std::uint32_t>(args.level));
  if (args.max_disparity >= 0) options.set_max_disparity_px(args.max_disparity);
  if (args.min_disparity >= 0) options.set_min_disparity_px(args.min_disparity);
  if (args.interest_threshold >= 0) options.set_interest_threshold(args.interest_threshold);
  if (args.refine_radius >= 0) options.set_refine_disparity_radius_px(args.refine_radius);
  if (args.uniqueness >= 0) options.set_uniqueness_margin(args.uniqueness);
  if (args.lr_check) options.set_left_right_check(true);

  std::unique_ptr<StereoGeometry> geometry;
  DangerRule danger;
  if (args.rectified) {
    geometry = std::make_unique<RectifiedGeometry>(args.focal_px, args.baseline_m, (left.cols - 1) / 2.0,
                                                   (left.rows - 1) / 2.0);
    danger.min_disparity_px = args.danger_disparity;
  } else {
    StatusOr<StereoRig> rig = ReadStereoRigYaml(args.calib);
    if (!rig.ok()) return std::cerr << "rover_lab stereo: " << rig.status().message() << "\n", kExitUsage;
    if (rig->left.width() != left.cols || rig->left.height() != left.rows) {
      std::cerr << "rover_lab stereo: " << args.calib << " is for " << rig->left.width() << "x" << rig->left.height()
                << " images, but " << args.left << " is " << left.cols << "x" << left.rows << "\n";
      return kExitUsage;
    }
    auto calibrated = std::make_unique<CalibratedGeometry>(*rig);
    // Repeats time the steady state, with the ray table the rover's perception builds once; a
    // single map would spend more on the table than it saves.
    if (args.repeat > 1) calibrated->CacheWholePixelRays();
    if (args.measured_band) {
      // Size the band from the lens's real curve instead of the thesis's +-10 rows / +-8 columns.
      options.set_epipolar_band_rows(static_cast<std::uint32_t>(std::ceil(calibrated->MaxCurveDeviationPx() + 0.5)));
      options.set_epipolar_slack_cols(1);
    }
    geometry = std::move(calibrated);
    danger.max_range_m = options.danger_distance_m();
  }
  auto mapper = TerrainMapper::Create(options);
  if (!mapper.ok()) return std::cerr << "rover_lab stereo: " << mapper.status().message() << "\n", kExitUsage;

  // Repeats compute over the same map, as the benchmark and a running rover do: the first run
  // pays for fresh buffers, the median is the steady state.
  TerrainMap computed;
  std::vector<double> times;
  for (int i = 0; i < std::max(1, args.repeat); ++i) {
    if (Status s = mapper->Compute(left, right, *geometry, danger, &computed); !s.ok()) {
      return std::cerr << "rover_lab stereo: " << s.message() << "\n", kExitUsage;
    }
    times.push_back(computed.times.total_ms);
  }
  StatusOr<TerrainMap> map = std::move(computed);
  std::sort(times.begin(), times.end());
  const double median_ms = times[times.size() / 2];

  if (!args.disparity_out.empty() && !cv::imwrite(args.disparity_out, DisparityImage(*map))) {
    return std::cerr << "rover_lab stereo: cannot write " << args.disparity_out << "\n", kExitUsage;
  }
  if (!args.cloud_out.empty() && !WriteCloud(*map, args.cloud_out)) {
    return std::cerr << "rover_lab stereo: cannot write " << args.cloud_out << "\n", kExitUsage;
  }
  if (!args.overlay_out.empty()) {
    // Thesis figs. 3.4-3.8: the left image with the points of each level in its own colour.
    cv::Mat picture;
    cv::cvtColor(left, picture, cv::COLOR_GRAY2BGR);
    for (const TerrainPoint& p : map->points) {
      const cv::Scalar colour = p.step_px >= 16 ? cv::Scalar(60, 60, 255) : p.step_px == 8 ? cv::Scalar(0, 170, 255)
                                : p.step_px == 4 ? cv::Scalar(60, 220, 60) : p.step_px == 2 ? cv::Scalar(255, 200, 0)
                                                                                 : cv::Scalar(255, 120, 200);
      cv::circle(picture, PixelOf(p), p.step_px >= 8 ? 2 : 1, colour, -1);
    }
    if (!cv::imwrite(args.overlay_out, picture)) {
      return std::cerr << "rover_lab stereo: cannot write " << args.overlay_out << "\n", kExitUsage;
    }
  }
  if (!args.mesh_out.empty() && !WriteMesh(*map, BuildTerrainMesh(*map, MeshOptionsFor(options)), args.mesh_out)) {
    return std::cerr << "rover_lab stereo: cannot write " << args.mesh_out << "\n", kExitUsage;
  }

  TruthReport truth;
  bool have_truth = false;
  if (!args.truth.empty()) {
    cv::Mat gt = cv::imread(args.truth, cv::IMREAD_UNCHANGED);
    if (gt.empty() || gt.size() != left.size()) {
      return std::cerr << "rover_lab stereo: " << args.truth << ": unreadable or not the images' size\n", kExitUsage;
    }
    gt.convertTo(gt, CV_16U);
    cv::Mat mask;
    if (!args.truth_mask.empty()) {
      mask = cv::imread(args.truth_mask, cv::IMREAD_GRAYSCALE);
      if (mask.size() != left.size()) {
        return std::cerr << "rover_lab stereo: " << args.truth_mask << ": unreadable or not the images' size\n", kExitUsage;
      }
    }
    truth = CompareWithTruth(*map, gt, args.truth_scale, mask);
    have_truth = true;
    if (!args.error_map_out.empty()) {
      // The left image dimmed, points in green when within a pixel of the truth, red otherwise.
      cv::Mat picture;
      cv::cvtColor(left / 2, picture, cv::COLOR_GRAY2BGR);
      for (const TerrainPoint& p : map->points) {
        const double expected = gt.at<std::uint16_t>(PixelOf(p)) / args.truth_scale;
        if (expected <= 0.0) continue;
        const bool good = std::abs(p.disparity() - expected) <= 1.0;
        picture.at<cv::Vec3b>(PixelOf(p)) = good ? cv::Vec3b(0, 160, 0) : cv::Vec3b(0, 0, 255);
      }
      if (!cv::imwrite(args.error_map_out, picture)) {
        return std::cerr << "rover_lab stereo: cannot write " << args.error_map_out << "\n", kExitUsage;
      }
    }
  }

  const TerrainStageTimes& t = map->times;
  if (args.json) {
    std::ostringstream out;
    out << "{\"points\": " << map->points.size() << ", \"time_ms\": " << median_ms << ", \"levels\": [";
    for (std::size_t i = 0; i < map->levels.size(); ++i) {
      const auto& l = map->levels[i];
      out << (i ? ", " : "") << "{\"step_px\": " << l.step_px << ", \"examined\": " << l.examined
          << ", \"interesting\": " << l.interesting << ", \"matched\": " << l.matched << ", \"dangerous\": " << l.dangerous
          << ", \"grown\": " << l.grown << "}";
    }
    out << "], \"stages_ms\": {\"wavelet\": " << t.wavelet_ms << ", \"signature\": " << t.signature_ms
        << ", \"interest\": " << t.interest_ms << ", \"correlation\": " << t.correlation_ms
        << ", \"triangulation\": " << t.triangulation_ms << "}";
    if (have_truth) {
      out << ", \"truth\": {\"points_with_truth\": " << truth.with_truth << ", \"bad_over_1px\": " << truth.bad
          << ", \"bad_fraction\": " << (truth.with_truth ? static_cast<double>(truth.bad) / truth.with_truth : 0.0) << "}";
    }
    out << "}\n";
    std::cout << out.str();
  } else {
    std::printf("%zu points in %.2f ms (median of %d)\n", map->points.size(), median_ms, std::max(1, args.repeat));
    for (const auto& l : map->levels) {
      std::printf("  level %2d: %6d examined, %6d interesting, %6d matched, %6d dangerous", l.step_px, l.examined,
                  l.interesting, l.matched, l.dangerous);
      if (l.grown > 0) std::printf(", %6d grown", l.grown);
      std::printf("\n");
    }
    std::printf("  stages ms: wavelet %.2f, signature %.2f, interest %.2f, correlation %.2f, triangulation %.2f\n",
                t.wavelet_ms, t.signature_ms, t.interest_ms, t.correlation_ms, t.triangulation_ms);
    if (have_truth) {
      std::printf("  against truth: %d points with truth, %d off by more than 1 px (%.2f%%)\n", truth.with_truth,
                  truth.bad, truth.with_truth ? 100.0 * truth.bad / truth.with_truth : 0.0);
      for (const auto& [step, counts] : truth.by_step) {
        std::printf("    level %2d: %6d with truth, %5.2f%% off\n", step, counts.first,
                    counts.first ? 100.0 * counts.second / counts.first : 0.0);
      }
    }
  }
  return 0;
}

}  // namespace

void AddStereoCommand(CLI::App& app) {
  auto args = std::make_shared<StereoArgs>();
  CLI::App* cmd = app.add_subcommand("stereo", "terrain map (thesis 3.1) of a stereo pair from files");
  cmd->add_option("--left", args->left, "left image (8-bit)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--right", args->right, "right image (8-bit, same size)")->required()->check(CLI::ExistingFile);
  auto* calib = cmd->add_option("--calib", args->calib, "OpenCV YAML stereo calibration (M1 D1 M2 D2 R T)");
  auto* rect = cmd->add_flag("--rectified", args->rectified,
                             "rows are epipolar lines (a rectified pair from elsewhere: the whole image is "
                             "searched, interest threshold 0.15)");
  calib->excludes(rect);
  cmd->add_option("--level", args->level, "final step in pixels: 16, 8, 4, 2 or 1 (default 4)");
  cmd->add_option("--disparity-out", args->disparity_out, "KITTI-style disparity PNG (uint16, disparity*256, 0 = none)");
  cmd->add_option("--cloud-out", args->cloud_out, "PLY of the triangulated points (needs metric geometry)");
  cmd->add_option("--mesh-out", args->mesh_out, "PLY mesh over the points");
  cmd->add_option("--overlay-out", args->overlay_out, "PNG: the left image with each level's points in its own colour");
  cmd->add_flag("--json", args->json, "print {points, time_ms, levels, stages_ms} as JSON");
  cmd->add_option("--danger-disparity", args->danger_disparity,
                  "rectified: refine only points with at least this disparity (default: every interesting point)");
  cmd->add_option("--min-disparity", args->min_disparity, "smallest disparity searched (default 0)");
  cmd->add_option("--max-disparity", args->max_disparity, "largest disparity searched (default 64)");
  cmd->add_option("--interest-threshold", args->interest_threshold, "texture distance above which a point is interesting");
  cmd->add_option("--refine-radius", args->refine_radius, "refined points search +/- this around the parent's disparity (0 = full range)");
  cmd->add_option("--uniqueness", args->uniqueness, "reject matches whose runner-up is within this score of the best");
  cmd->add_flag("--lr-check", args->lr_check, "keep only matches that match back (left-right consistency)");
  cmd->add_flag("--measured-band", args->measured_band,
                "calibrated: size the epipolar band from the lens's measured curve, not the thesis's +-10 rows");
  cmd->add_option("--focal-px", args->focal_px, "rectified: focal length in pixels, for 3-D points");
  cmd->add_option("--baseline-m", args->baseline_m, "rectified: baseline in metres, for 3-D points");
  cmd->add_option("--options", args->options_file, "TerrainMapOptions text file merged over the defaults");
  cmd->add_option("--truth", args->truth, "ground-truth disparity image to grade against");
  cmd->add_option("--truth-scale", args->truth_scale, "truth pixel value per pixel of disparity (Middlebury x4: 4, KITTI: 256)");
  cmd->add_option("--truth-mask", args->truth_mask, "grade only where this mask is non-zero");
  cmd->add_option("--error-map-out", args->error_map_out, "PNG: points within 1 px of the truth green, others red");
  cmd->add_option("--repeat", args->repeat, "run this many times and report the median time");
  cmd->callback([args, cmd] {
    if (!args->rectified && args->calib.empty()) {
      std::cerr << "rover_lab stereo: give --calib FILE or --rectified\n";
      throw CLI::RuntimeError(kExitUsage);
    }
    const int code = Run(*args);
    if (code != 0) throw CLI::RuntimeError(code);
  });
  (void)cmd;
}

}  // namespace rover
