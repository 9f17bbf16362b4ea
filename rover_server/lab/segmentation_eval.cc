#include "rover_server/lab/segmentation_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/geometry/pose2.h"
#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/segmentation/sample_segmenter.h"
#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

double Uniform(std::mt19937_64& rng, double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); }

// A roaming yard like thesis fig. 4.13's (deploy/worlds/sample_field.textproto), drawn anew from
// the seed: scattered samples at about a thirteenth of a sample per workspace, clusters of three
// closely spaced ones (fig. 3.25), obstacle rocks whose shadows and outlines reach into view, pits
// whose rims are edges without a stone, a sun low enough for long shadows.
proto::World DrawYard(std::uint64_t seed, std::vector<Eigen::Vector2d>* clusters) {
  std::mt19937_64 rng(seed * 7919 + 17);
  proto::World w;
  w.set_name("segmentation_eval");
  w.set_size_x_m(6.0);
  w.set_size_y_m(6.0);
  w.mutable_relief()->set_amplitude_m(0.02);
  w.mutable_relief()->set_wavelength_m(2.5);
  w.set_base_softness(0.4);
  w.mutable_sun()->set_azimuth_deg(Uniform(rng, 0, 360));
  w.mutable_sun()->set_elevation_deg(Uniform(rng, 30, 70));
  w.set_start_x_m(0.5);
  w.set_start_y_m(0.5);
  clusters->clear();
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector2d centre(Uniform(rng, 1.0, 5.0), Uniform(rng, 1.0, 5.0));
    clusters->push_back(centre);
    const double turn = Uniform(rng, 0, 2 * kPi);
    for (int k = 0; k < 3; ++k) {
      const double angle = turn + k * 2 * kPi / 3;
      const double spread = Uniform(rng, 0.035, 0.05);  // centre to cluster centre: stones 6-9 cm apart
      proto::Rock* rock = w.add_rocks();
      const double a = 0.5 * Uniform(rng, 0.02, 0.04);
      rock->set_x_m(centre.x() + spread * std::cos(angle));
      rock->set_y_m(centre.y() + spread * std::sin(angle));
      rock->set_radius_x_m(a);
      rock->set_radius_y_m(a * Uniform(rng, 0.7, 1.0));
      rock->set_radius_z_m(a * Uniform(rng, 0.55, 0.9));
      rock->set_embed_m(rock->radius_z_m() * Uniform(rng, 0.1, 0.35));
      rock->set_yaw_deg(Uniform(rng, 0, 180));
      rock->set_sample(true);
    }
  }
  for (int p = 0; p < 3; ++p) {
    proto::Pit* pit = w.add_pits();
    pit->set_x_m(Uniform(rng, 0.5, 5.5));
    pit->set_y_m(Uniform(rng, 0.5, 5.5));
    pit->set_radius_m(Uniform(rng, 0.1, 0.25));
    pit->set_depth_m(Uniform(rng, 0.02, 0.05));
  }
  proto::RandomFill* f = w.mutable_random();
  f->set_seed(seed);
  f->set_obstacle_rocks_per_m2(0.3);
  f->set_obstacle_radius_min_m(0.05);
  f->set_obstacle_radius_max_m(0.15);
  f->set_sample_rocks_per_m2(1.0);
  f->set_sample_size_min_m(0.02);
  f->set_sample_size_max_m(0.06);
  f->set_soil_patches(6);
  f->set_keep_clear_radius_m(0.0);
  return w;
}

// The rover somewhere in the yard, its body clear of rocks; one time in twenty drawn so that one of
// the clusters lies in the workspace (fig. 3.25's denser distribution).
bool DrawPose(const SimWorld& world, const std::vector<Eigen::Vector2d>& clusters,
              const proto::SegmentationOptions& o, std::mt19937_64& rng, Pose2* pose) {
  const double ws_x = 0.5 * (o.workspace_x_min_m() + o.workspace_x_max_m());
  for (int tries = 0; tries < 1000; ++tries) {
    double x, y, yaw = Uniform(rng, -kPi, kPi);
    if (!clusters.empty() && Uniform(rng, 0, 1) < 0.05) {
      const Eigen::Vector2d& c = clusters[std::uniform_int_distribution<std::size_t>(0, clusters.size() - 1)(rng)];
      const double ahead = ws_x + Uniform(rng, -0.05, 0.05), side = Uniform(rng, -0.06, 0.06);
      x = c.x() - ahead * std::cos(yaw) + side * std::sin(yaw);
      y = c.y() - ahead * std::sin(yaw) - side * std::cos(yaw);
    } else {
      x = Uniform(rng, 0.6, world.size_x_m() - 0.6);
      y = Uniform(rng, 0.6, world.size_y_m() - 0.6);
    }
    if (!world.InsideYard(x, y) || x < 0.5 || y < 0.5 || x > world.size_x_m() - 0.5 || y > world.size_y_m() - 0.5) continue;
    if (!world.RocksNear(x, y, 0.34).empty()) continue;  // wheels and body on the soil
    *pose = {x, y, yaw};
    return true;
  }
  return false;
}


}  // namespace

GradeResult GradeImage(const std::vector<GradedSample>& truth, const std::vector<GradedBlob>& blobs,
                       double correct_error_m, double questionable_error_m) {
  GradeResult out;
  std::map<std::uint32_t, int> pixels;
  for (const GradedSample& t : truth) pixels[t.id] = t.pixels;
  bool false_positive = false, merged = false, off = false;
  std::map<std::uint32_t, double> best;  // per sample a blob found
  char text[128];
  for (const GradedBlob& b : blobs) {
    if (b.covered.empty()) {
      false_positive = true;
      out.why += "blob " + std::to_string(b.number) + " on no sample; ";
      continue;
    }
    int substantial = 0;
    std::size_t nearest = 0;
    for (std::size_t k = 0; k < b.covered.size(); ++k) {
      const auto [id, count] = b.covered[k];
      substantial += count >= std::max(4, pixels[id] / 3);
      if (b.error_m[k] < b.error_m[nearest]) nearest = k;
    }
    if (b.error_m[nearest] > questionable_error_m) {
      false_positive = true;
      std::snprintf(text, sizeof(text), "blob %d located %.1f cm off its sample; ", b.number, 100 * b.error_m[nearest]);
      out.why += text;
      continue;
    }
    if (substantial >= 2) {
      merged = true;
      std::snprintf(text, sizeof(text), "blob %d merges %d samples; ", b.number, substantial);
      out.why += text;
    }
    // A merged blob finds every sample it covers substantially, at its own error to each.
    for (std::size_t k = 0; k < b.covered.size(); ++k) {
      const auto [id, count] = b.covered[k];
      if (k != nearest && count < std::max(4, pixels[id] / 3)) continue;
      auto it = best.find(id);
      if (it == best.end() || b.error_m[k] < it->second) best[id] = b.error_m[k];
    }
  }
  int missed = 0, required = 0;
  for (const GradedSample& t : truth) {
    if (!t.required) continue;
    ++required;
    auto it = best.find(t.id);
    if (it == best.end()) {
      ++missed;
      out.why += "sample " + std::to_string(t.id) + " not found; ";
      continue;
    }
    out.errors_m.push_back(it->second);
    if (it->second > correct_error_m) {
      off = true;
      std::snprintf(text, sizeof(text), "sample %u located %.1f cm off; ", t.id, 100 * it->second);
      out.why += text;
    }
  }
  out.grade = false_positive ? SegmentationGrade::kFalsePositive
              : missed > 0   ? SegmentationGrade::kFalseNegative
              : merged || off ? SegmentationGrade::kQuestionable
              : required > 0  ? SegmentationGrade::kCorrectSample
                              : SegmentationGrade::kCorrectNoSample;
  return out;
}

GradedView GradeSegmentedView(const SimWorld& world, const StereoRender& render, const Segmentation& seg,
                              const proto::SegmentationOptions& options, const SegmentationEvalOptions& eval) {
  GradedView view;
  // Truth: the collectable samples in the workspace, and every sample seen.
  std::map<std::uint32_t, ViewTruthSample>& truth = view.truth;
  for (int v = 0; v < render.left.id.rows; ++v) {
    for (int u = 0; u < render.left.id.cols; ++u) {
      const int id = render.left.id.at<int>(v, u);
      if (id <= 0) continue;
      const RockModel* rock = world.FindRock(static_cast<std::uint32_t>(id));
      if (!rock || !rock->sample) continue;
      ViewTruthSample& t = truth[rock->id];
      t.id = rock->id;
      const cv::Vec3f p = render.left.points_cam_m.at<cv::Vec3f>(v, u);
      t.centroid_left_m += Eigen::Vector3d(p[0], p[1], p[2]);
      ++t.pixels;
    }
  }
  const Eigen::Isometry3d T_rover_world = render.T_world_rover.inverse();
  for (auto& [id, t] : truth) {
    t.centroid_left_m /= t.pixels;
    const Eigen::Vector3d c = T_rover_world * world.FindRock(id)->center_m;
    const double b = eval.border_m;
    t.required = c.x() > options.workspace_x_min_m() + b && c.x() < options.workspace_x_max_m() - b &&
                 c.y() > options.workspace_y_min_m() + b && c.y() < options.workspace_y_max_m() - b && t.pixels >= 6;
    view.samples_in_workspace += t.required;
  }
  // The truth is in the true left camera's frame; the segmenter's points in the calibrated one.
  // Both are compared in the rover frame through their own mounts.
  const Eigen::Isometry3d T_rover_truecam = T_rover_world * render.left.T_world_cam;

  // Each offered blob against the truth: the sample rocks among its pixels.
  std::vector<GradedSample> graded_truth;
  for (const auto& [id, t] : truth) graded_truth.push_back({id, t.required, t.pixels});
  std::vector<GradedBlob> graded_blobs;
  for (const SegmentedBlob& b : seg.blobs) {
    if (b.verdict != BlobVerdict::kSample) continue;
    ++view.samples_found;
    std::map<std::uint32_t, int> covered;
    for (int v = b.box.y; v < b.box.y + b.box.height; ++v) {
      for (int u = b.box.x; u < b.box.x + b.box.width; ++u) {
        if (seg.stages.labels.at<int>(v, u) != b.number) continue;
        const int id = render.left.id.at<int>(v, u);
        if (id > 0 && truth.count(static_cast<std::uint32_t>(id))) ++covered[static_cast<std::uint32_t>(id)];
      }
    }
    GradedBlob& g = graded_blobs.emplace_back();
    g.number = b.number;
    for (const auto& [id, count] : covered) {
      g.covered.emplace_back(id, count);
      g.error_m.push_back((b.p_rover_m - T_rover_truecam * truth[id].centroid_left_m).norm());
    }
  }
  view.graded = GradeImage(graded_truth, graded_blobs, eval.correct_error_m, eval.questionable_error_m);
  return view;
}

void WriteGradedOverlay(const StereoRender& render, const Segmentation& seg, const GradedView& view,
                        const std::string& path) {
  const std::map<std::uint32_t, ViewTruthSample>& truth = view.truth;
  cv::Mat picture;
  cv::cvtColor(render.left.image, picture, cv::COLOR_GRAY2BGR);
  cv::rectangle(picture, seg.workspace, cv::Scalar(255, 128, 0));
  for (int v = 0; v < picture.rows; ++v) {
    for (int u = 0; u < picture.cols; ++u) {
      const int id = render.left.id.at<int>(v, u);
      auto it = truth.find(static_cast<std::uint32_t>(std::max(id, 0)));
      if (it != truth.end() && (u == 0 || render.left.id.at<int>(v, u - 1) != id || v == 0 ||
                                render.left.id.at<int>(v - 1, u) != id)) {
        picture.at<cv::Vec3b>(v, u) = it->second.required ? cv::Vec3b(255, 255, 0) : cv::Vec3b(160, 160, 0);
      }
      if (seg.stages.kept_points.at<unsigned char>(v, u)) picture.at<cv::Vec3b>(v, u) = cv::Vec3b(0, 200, 0);
      else if (seg.stages.texture_points.at<unsigned char>(v, u)) picture.at<cv::Vec3b>(v, u) = cv::Vec3b(0, 200, 255);
    }
  }
  for (const SegmentedBlob& b : seg.blobs) {
    const cv::Scalar colour = b.verdict == BlobVerdict::kSample ? cv::Scalar(0, 0, 255) : cv::Scalar(200, 0, 200);
    cv::rectangle(picture, b.box, colour);
    cv::putText(picture, std::to_string(b.number), b.box.tl() + cv::Point(0, -2), cv::FONT_HERSHEY_PLAIN, 0.8, colour);
    cv::drawMarker(picture, cv::Point(static_cast<int>(std::lround(b.centroid_px.x())), static_cast<int>(std::lround(b.centroid_px.y()))),
                   colour, cv::MARKER_CROSS, 5);
  }
  cv::Mat big;
  cv::resize(picture, big, cv::Size(), 2, 2, cv::INTER_NEAREST);
  cv::imwrite(path, big);
}

void SegmentationEvalResult::Count(SegmentationGrade grade) {
  ++images;
  switch (grade) {
    case SegmentationGrade::kCorrectSample: ++correct_sample; break;
    case SegmentationGrade::kCorrectNoSample: ++correct_no_sample; break;
    case SegmentationGrade::kQuestionable: ++questionable; break;
    case SegmentationGrade::kFalsePositive: ++false_positive; break;
    case SegmentationGrade::kFalseNegative: ++false_negative; break;
  }
}

std::string SegmentationResultJson(const SegmentationEvalResult& r) {
  char error[32] = "null";
  if (std::isfinite(r.centroid_error_median_m)) std::snprintf(error, sizeof(error), "%.4f", r.centroid_error_median_m);
  char text[512];
  std::snprintf(text, sizeof(text),
                "{\"images\": %d, \"correct_sample\": %d, \"correct_no_sample\": %d, \"questionable\": %d, "
                "\"false_positive\": %d, \"false_negative\": %d, \"percent_correct\": %.2f, "
                "\"percent_false_positive\": %.2f, \"centroid_error_median_m\": %s, \"images_with_sample\": %d, "
                "\"median_time_ms\": %.3f}",
                r.images, r.correct_sample, r.correct_no_sample, r.questionable, r.false_positive, r.false_negative,
                r.percent_correct(), r.percent_false_positive(), error, r.images_with_sample, r.median_time_ms);
  return text;
}

const char* SegmentationGradeName(SegmentationGrade grade) {
  switch (grade) {
    case SegmentationGrade::kCorrectSample: return "correct_sample";
    case SegmentationGrade::kCorrectNoSample: return "correct_no_sample";
    case SegmentationGrade::kQuestionable: return "questionable";
    case SegmentationGrade::kFalsePositive: return "false_positive";
    case SegmentationGrade::kFalseNegative: return "false_negative";
  }
  return "?";
}

StatusOr<SegmentationEvalResult> EvaluateSegmentationOnSim(const StereoRig& calibration,
                                                           const proto::SegmentationOptions& options,
                                                           const SegmentationEvalOptions& eval) {
  if (eval.images < 1) return Status::Error("--images must be at least 1");
  if (eval.shard_count < 1 || eval.shard_index < 0 || eval.shard_index >= eval.shard_count) {
    return Status::Error("the shard must be K/N with 1 <= K <= N");
  }
  if (!(eval.near_m > 0.0)) return Status::Error("the locator's near_m must be > 0");
  CalibratedGeometry geometry(calibration, eval.near_m);
  geometry.CacheWholePixelRays();
  auto segmenter = SampleSegmenter::Create(options, &geometry);
  if (!segmenter.ok()) return segmenter.status();

  SegmentationEvalResult result;
  std::vector<double> times;
  std::unique_ptr<SimWorld> world;
  std::unique_ptr<StereoRenderer> renderer;
  std::vector<Eigen::Vector2d> clusters;
  int world_block = -1;
  StereoRender render;
  Segmentation seg;
  for (int i = 0; i < eval.images; ++i) {
    if (i % eval.shard_count != eval.shard_index) continue;
    const int block = i / std::max(1, eval.images_per_world);
    if (block != world_block) {
      auto built = SimWorld::FromProto(DrawYard(eval.seed * 100003 + static_cast<std::uint64_t>(block), &clusters));
      if (!built.ok()) return built.status();
      world = std::make_unique<SimWorld>(std::move(built).value());
      auto created = StereoRenderer::Create(*world, DefaultSimStereoOptions());
      if (!created.ok()) return created.status();
      renderer = std::move(created).value();
      if (calibration.left.width() != renderer->rig(StereoResolution::kSubsampled).left.width() ||
          calibration.left.height() != renderer->rig(StereoResolution::kSubsampled).left.height()) {
        return Status::Error("the calibration is not for the simulated cameras' 256x243 images");
      }
      world_block = block;
    }
    std::mt19937_64 rng(eval.seed * 1000003 + static_cast<std::uint64_t>(i));
    Pose2 pose;
    if (!DrawPose(*world, clusters, options, rng, &pose)) return Status::Error("no pose clear of rocks in the yard");
    const Eigen::Isometry3d T_world_rover = PoseOnTerrain(*world, pose);
    renderer->Render(T_world_rover, StereoResolution::kSubsampled, eval.seed * 1000 + static_cast<std::uint64_t>(i), &render);

    if (Status s = segmenter->Segment(render.left.image, render.right.image, &seg); !s.ok()) return s;
    const GradedView view = GradeSegmentedView(*world, render, seg, options, eval);
    const GradeResult& graded = view.graded;
    const int required = view.samples_in_workspace;
    SegmentationEvalImage row;
    row.index = i;
    row.samples_in_workspace = required;
    row.samples_found = view.samples_found;
    row.time_ms = seg.time_ms;
    times.push_back(seg.time_ms);
    row.grade = graded.grade;
    row.why = graded.why;
    result.centroid_errors_m.insert(result.centroid_errors_m.end(), graded.errors_m.begin(), graded.errors_m.end());
    result.Count(row.grade);
    result.images_with_sample += required > 0;
    if (!eval.out_dir.empty() && row.grade != SegmentationGrade::kCorrectSample &&
        row.grade != SegmentationGrade::kCorrectNoSample) {
      char name[96];
      std::snprintf(name, sizeof(name), "/seg_%04d_%s.png", i, SegmentationGradeName(row.grade));
      WriteGradedOverlay(render, seg, view, eval.out_dir + name);
    }
    result.per_image.push_back(std::move(row));
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return std::nan("");
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  result.centroid_error_median_m = median(result.centroid_errors_m);
  result.median_time_ms = median(times);
  return result;
}

}  // namespace rover
