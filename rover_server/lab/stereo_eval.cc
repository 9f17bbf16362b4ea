#include "rover_server/lab/stereo_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>

#include <opencv2/imgcodecs.hpp>

#include <opencv2/imgproc.hpp>

#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/perception/terrain_mapper.h"
#include "rover_server/perception/terrain_mesh.h"
#include "rover_server/sim/rover_body.h"

namespace rover {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// How the eval's poses are drawn: the rover's centre at least `clear_m` from every rock, facing
// (within +-yaw_spread_deg) a rock whose edge lies within `reach_m`.
struct PoseDraw {
  double clear_m, reach_m, yaw_spread_deg;
  int tries;
  const char* what;  // for the error when the world has none
};
// Looking towards a rock 0.4-1.6 m away: maps of empty soil would say little about accuracy or
// coverage.
constexpr PoseDraw kFacingARock{0.45, 1.6, 25.0, 500, "rock-facing pose clear of rocks"};
// Coming up to a rock, as the rover does to sample it: the rock and its shadow then lie in the
// ground patches between the wheels, which the texture operator takes for soil, a view the other
// draw never gives.
constexpr PoseDraw kComingUpToARock{0.2, 0.45, 10.0, 2000, "pose coming up to a rock clear of rocks"};

bool DrawPose(const SimWorld& world, const PoseDraw& draw, std::mt19937_64& rng, Pose2* pose) {
  std::uniform_real_distribution<double> ux(0.5, world.size_x_m() - 0.5), uy(0.5, world.size_y_m() - 0.5);
  std::uniform_real_distribution<double> offset(-DegToRad(draw.yaw_spread_deg), DegToRad(draw.yaw_spread_deg));
  for (int tries = 0; tries < draw.tries; ++tries) {
    const double x = ux(rng), y = uy(rng);
    if (!world.RocksNear(x, y, draw.clear_m).empty()) continue;
    const auto nearby = world.RocksNear(x, y, draw.reach_m);
    if (nearby.empty()) continue;
    const RockModel* target = nearby[std::uniform_int_distribution<std::size_t>(0, nearby.size() - 1)(rng)];
    const double bearing = std::atan2(target->center_m.y() - y, target->center_m.x() - x);
    *pose = {x, y, WrapAngleRad(bearing + offset(rng))};
    return true;
  }
  return false;
}

// The surface point nearest a map point's estimate among the pixels whose centres lie in the box
// floor(u) - grow .. ceil(u) + grow (the same in v) and within max_px of (u, v): its error in
// metres, and the point in *truth. Infinity where all of them see sky.
double NearestTruth(const SimCameraView& view, const TerrainPoint& p, int grow, double max_px,
                    Eigen::Vector3f* truth) {
  const int u0 = static_cast<int>(std::floor(p.u)) - grow, v0 = static_cast<int>(std::floor(p.v)) - grow;
  const int u1 = static_cast<int>(std::ceil(p.u)) + grow, v1 = static_cast<int>(std::ceil(p.v)) + grow;
  double best = std::numeric_limits<double>::infinity();
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      if (u < 0 || v < 0 || u >= view.points_cam_m.cols || v >= view.points_cam_m.rows) continue;
      if (std::hypot(u - p.u, v - p.v) > max_px) continue;
      const cv::Vec3f t = view.points_cam_m.at<cv::Vec3f>(v, u);
      if (!std::isfinite(t[0])) continue;
      const Eigen::Vector3f candidate(t[0], t[1], t[2]);
      const double error = (p.p_left_m - candidate).norm();
      if (error < best) {
        best = error;
        *truth = candidate;
      }
    }
  }
  return best;
}

// The renderer's truth for a map point: the surface point seen at its pixel. A point placed
// between pixel centres (place_at_texture_centroid) is graded against the pixel centres around
// it (up to four) and the nearest of their surface points wins: at a rock's outline the truth
// is sampled by one ray per pixel while the image mixes rock and soil there, so the nearest
// centre alone may be the soil behind a point that sits on the outline. Points on the grid have
// one pixel, so the thesis's maps are graded exactly as before. False where all of them see sky.
bool TruthFor(const SimCameraView& view, const TerrainPoint& p, Eigen::Vector3f* truth) {
  return std::isfinite(NearestTruth(view, p, 0, std::numeric_limits<double>::infinity(), truth));
}

// Whether a bad point lies on a true surface one pixel away: the truth at one of the pixels
// within 1.5 px of it (the 3 x 3 around its nearest pixel, or the 4 x 4 around a point between
// pixels) is within `tolerance_m` of its estimate. Such a point measured a rock's outline and was
// placed up to a pixel beside it (a window straddling the outline cannot place it better), as
// against a mismatch, whose estimate lies on no surface near its pixel.
bool OnSurfaceWithinOnePixel(const SimCameraView& view, const TerrainPoint& p, double tolerance_m) {
  Eigen::Vector3f nearest;
  return NearestTruth(view, p, 1, 1.5, &nearest) <= tolerance_m;
}

// The surface the mesh claims against the truth: each pixel inside triangle (a, b, c) whose true
// range is inside the look-ahead, with the 3-D point interpolated from the corners' (barycentric
// in the image), counted, and counted again when it is more than bad_error_m from the truth (a
// triangle bridging a rock to the soil behind it claims a surface that is not there). `counted`
// (CV_8UC1, the image's size) marks the pixels counted already, so that a pixel on an edge two
// triangles share counts once.
void CountMeshPixelsOff(const SimCameraView& view, const TerrainPoint& a, const TerrainPoint& b, const TerrainPoint& c,
                        const StereoEvalOptions& eval, cv::Mat* counted, std::size_t* pixels, std::size_t* off) {
  if (!a.has_xyz || !b.has_xyz || !c.has_xyz) return;
  const double det = (b.v - c.v) * (a.u - c.u) + (c.u - b.u) * (a.v - c.v);
  if (std::abs(det) < 1e-9) return;
  const int u0 = std::max(0, static_cast<int>(std::floor(std::min({a.u, b.u, c.u}))));
  const int u1 = std::min(view.points_cam_m.cols - 1, static_cast<int>(std::ceil(std::max({a.u, b.u, c.u}))));
  const int v0 = std::max(0, static_cast<int>(std::floor(std::min({a.v, b.v, c.v}))));
  const int v1 = std::min(view.points_cam_m.rows - 1, static_cast<int>(std::ceil(std::max({a.v, b.v, c.v}))));
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) {
      const double wa = ((b.v - c.v) * (u - c.u) + (c.u - b.u) * (v - c.v)) / det;
      const double wb = ((c.v - a.v) * (u - c.u) + (a.u - c.u) * (v - c.v)) / det;
      const double wc = 1.0 - wa - wb;
      if (wa < 0.0 || wb < 0.0 || wc < 0.0 || counted->at<unsigned char>(v, u)) continue;
      counted->at<unsigned char>(v, u) = 1;
      const float range = view.range_m.at<float>(v, u);
      if (!(range <= eval.lookahead_m)) continue;
      const cv::Vec3f t = view.points_cam_m.at<cv::Vec3f>(v, u);
      const Eigen::Vector3f claimed = static_cast<float>(wa) * a.p_left_m + static_cast<float>(wb) * b.p_left_m +
                                      static_cast<float>(wc) * c.p_left_m;
      ++*pixels;
      *off += (claimed - Eigen::Vector3f(t[0], t[1], t[2])).norm() > eval.bad_error_m;
    }
  }
}

// Each pixel's distance to the nearest outline pixel (CV_32F): one with a 4-neighbour that sees
// another rock, the soil or the sky (`id` is the renderer's CV_32S surface id per pixel).
cv::Mat OutlineDistance(const cv::Mat& id) {
  cv::Mat not_outline(id.size(), CV_8UC1, cv::Scalar(255)), distance;
  for (int v = 0; v < id.rows; ++v) {
    for (int u = 0; u < id.cols; ++u) {
      const int own = id.at<int>(v, u);
      if ((u > 0 && id.at<int>(v, u - 1) != own) || (u + 1 < id.cols && id.at<int>(v, u + 1) != own) ||
          (v > 0 && id.at<int>(v - 1, u) != own) || (v + 1 < id.rows && id.at<int>(v + 1, u) != own)) {
        not_outline.at<unsigned char>(v, u) = 0;
      }
    }
  }
  cv::distanceTransform(not_outline, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  return distance;
}

// The --dump pictures of map `index`: eval_NN.png (the error picture, twice the size) and the
// rendered pair. Rock pixels inside the look-ahead are tinted blue near a point, light blue under
// the mesh, magenta uncovered, dark purple uncovered where both cameras do not see them whole
// (dark blue beyond the look-ahead); points green within 1 cm, yellow within bad_error_m, red
// beyond (or without truth).
void WriteErrorPicture(const StereoRender& render, const TerrainMap& map, const cv::Mat& covered,
                       const cv::Mat& mesh_covered, const cv::Mat& unseen, const StereoEvalOptions& eval, int index) {
  cv::Mat picture;
  cv::cvtColor(render.left.image, picture, cv::COLOR_GRAY2BGR);
  for (int v = 0; v < picture.rows; ++v) {
    for (int u = 0; u < picture.cols; ++u) {
      if (render.left.id.at<int>(v, u) <= 0) continue;
      const bool near = render.left.range_m.at<float>(v, u) <= eval.lookahead_m;
      picture.at<cv::Vec3b>(v, u) = !near                                 ? cv::Vec3b(120, 60, 60)
                                    : covered.at<unsigned char>(v, u)      ? cv::Vec3b(200, 120, 0)
                                    : mesh_covered.at<unsigned char>(v, u) ? cv::Vec3b(230, 200, 120)
                                    : unseen.at<unsigned char>(v, u)       ? cv::Vec3b(110, 0, 110)
                                                                           : cv::Vec3b(255, 0, 255);
    }
  }
  for (const TerrainPoint& p : map.points) {
    const int u = static_cast<int>(std::lround(p.u)), v = static_cast<int>(std::lround(p.v));
    Eigen::Vector3f truth;
    const double error = p.has_xyz && TruthFor(render.left, p, &truth) ? (p.p_left_m - truth).norm() : 1e9;
    const cv::Vec3b colour = error < 0.01 ? cv::Vec3b(0, 200, 0) : error < eval.bad_error_m ? cv::Vec3b(0, 220, 255)
                                                                                           : cv::Vec3b(0, 0, 255);
    picture.at<cv::Vec3b>(v, u) = colour;
  }
  cv::Mat big;
  cv::resize(picture, big, cv::Size(), 2, 2, cv::INTER_NEAREST);
  char name[64];
  std::snprintf(name, sizeof(name), "/eval_%02d.png", index);
  cv::imwrite(eval.dump_dir + name, big);
  std::snprintf(name, sizeof(name), "/eval_%02d_left.png", index);
  cv::imwrite(eval.dump_dir + name, render.left.image);
  std::snprintf(name, sizeof(name), "/eval_%02d_right.png", index);
  cv::imwrite(eval.dump_dir + name, render.right.image);
}

}  // namespace

StatusOr<StereoEvalResult> EvaluateStereoOnSim(const SimWorld& world, const StereoRenderer& renderer,
                                               const StereoRig& calibration, const proto::PerceptionOptions& options,
                                               const StereoEvalOptions& eval) {
  const StereoResolution resolution = eval.full_resolution ? StereoResolution::kFull : StereoResolution::kSubsampled;
  const StereoRig& true_rig = renderer.rig(resolution);
  if (calibration.left.width() != true_rig.left.width() || calibration.left.height() != true_rig.left.height()) {
    return Status::Error("the calibration is for " + std::to_string(calibration.left.width()) + "x" +
                         std::to_string(calibration.left.height()) + " images, the renders are " +
                         std::to_string(true_rig.left.width()) + "x" + std::to_string(true_rig.left.height()));
  }
  if (eval.only_map >= 0 && !eval.given_poses.empty()) {
    return Status::Error("a map of the random draw (--map) and given poses (--pose) exclude each other");
  }
  if (eval.only_map >= eval.poses) {
    return Status::Error("map " + std::to_string(eval.only_map) + " is not among the " + std::to_string(eval.poses) +
                         " poses drawn (the maps are numbered from 0)");
  }
  proto::TerrainMapOptions map_options = options.terrain_map();
  CalibratedGeometry geometry(calibration, options.near_m() > 0 ? options.near_m() : 0.2,
                              options.far_m() > 0 ? options.far_m() : 6.0);
  geometry.CacheWholePixelRays();  // as the rover's perception does, so the maps' times are the rover's
  if (options.measured_epipolar_band()) {
    map_options.set_epipolar_band_rows(static_cast<std::uint32_t>(std::ceil(geometry.MaxCurveDeviationPx() + 0.5)));
    map_options.set_epipolar_slack_cols(1);
  }
  auto mapper = TerrainMapper::Create(map_options);
  if (!mapper.ok()) return mapper.status();
  std::optional<OpenCvPeerMapper> peer;
  if (eval.peer) {
    auto created = OpenCvPeerMapper::Create(calibration, *eval.peer);
    if (!created.ok()) return created.status();
    peer = std::move(created).value();
  }
  TerrainMap map_storage;
  DangerRule danger;
  danger.max_range_m = map_options.danger_distance_m();

  std::mt19937_64 rng(eval.seed);
  const PoseDraw& draw = eval.approach ? kComingUpToARock : kFacingARock;
  StereoEvalResult result;
  std::vector<double> errors, errors_half;
  std::size_t rock_covered = 0, soil_points = 0;
  std::size_t interior_seen = 0, interior_covered = 0;  // seen rock reach or more inside its outline
  const int half_window = static_cast<int>(map_options.correlation_window()) / 2;
  const Eigen::Isometry3d T_right_left = true_rig.T_rightcam_leftcam();
  StereoRender render;
  // A single map of the draw needs the poses up to it: each pose's draw depends on those before.
  const int poses = !eval.given_poses.empty() ? static_cast<int>(eval.given_poses.size())
                    : eval.only_map >= 0      ? eval.only_map + 1
                                              : eval.poses;
  for (int i = 0; i < poses; ++i) {
    Pose2 pose;
    if (!eval.given_poses.empty()) {
      pose = eval.given_poses[static_cast<std::size_t>(i)];
    } else if (!DrawPose(world, draw, rng, &pose)) {
      return Status::Error(std::string("the world has no ") + draw.what);
    }
    if (eval.only_map >= 0 && i != eval.only_map) continue;
    if (eval.shard_count > 1 && i % eval.shard_count != eval.shard_index) continue;
    renderer.Render(PoseOnTerrain(world, pose), resolution, eval.seed * 1000 + static_cast<std::uint64_t>(i), &render);
    const Status mapped = peer ? peer->Compute(render.left.image, render.right.image, &map_storage)
                               : mapper->Compute(render.left.image, render.right.image, geometry, danger, &map_storage);
    if (!mapped.ok()) return mapped;
    const TerrainMap* map = &map_storage;
    ++result.maps;
    // This map's counts; the totals are their sums.
    StereoEvalMap& row = result.per_map.emplace_back();
    row.index = i;
    row.pose = pose;
    row.time_ms = map->times.total_ms;
    row.map_points = map->points.size();
    // "Plain soil": soil pixels more than a correlation window from any rock, so a rock's own
    // shadow and outline do not count against the map.
    cv::Mat rock_mask = render.left.id > 0, near_rock;
    cv::dilate(rock_mask, near_rock, cv::Mat(), cv::Point(-1, -1), 6);
    const cv::Mat plain_soil = (render.left.id == 0) & (near_rock == 0);
    const bool debug = std::getenv("ROVER_EVAL_DEBUG") != nullptr;
    cv::Mat rock_distance;  // debug output only: pixels to the nearest rock pixel
    if (debug) cv::distanceTransform(render.left.id <= 0, rock_distance, cv::DIST_L2, 3);
    // Coverage: a rock pixel counts when a point lies within half the final step of it.
    const int reach = std::max(1, static_cast<int>(map_options.final_step_px()) / 2);
    cv::Mat covered(render.left.image.size(), CV_8UC1, cv::Scalar(0));
    // Points placed off the grid (place_at_texture_centroid) cover and count at their nearest
    // pixel.
    for (const TerrainPoint& p : map->points) {
      const int u = static_cast<int>(std::lround(p.u)), v = static_cast<int>(std::lround(p.v));
      cv::rectangle(covered, cv::Point(u - reach, v - reach), cv::Point(u + reach, v + reach), cv::Scalar(1), cv::FILLED);
      if (plain_soil.at<unsigned char>(v, u)) ++soil_points;
      if (debug) {
        Eigen::Vector3f truth = Eigen::Vector3f::Constant(std::nanf(""));
        TruthFor(render.left, p, &truth);
        // Where the truth lands in the right image (the true rig), and the error left when the
        // match is put there exactly (the calibration's share of the error).
        double ur_true = std::nan(""), vr_true = std::nan(""), ul_true = std::nan(""), vl_true = std::nan("");
        double calib_error = std::nan("");
        if (std::isfinite(truth.x())) {
          const Eigen::Vector3d p_right = T_right_left * truth.cast<double>();
          if (p_right.z() > 0.0) {
            const Eigen::Vector2d m = true_rig.right.Project(p_right);
            ur_true = m.x();
            vr_true = m.y();
            const Eigen::Vector2d l = true_rig.left.Project(truth.cast<double>());
            ul_true = l.x();
            vl_true = l.y();
            Eigen::Vector3f at_truth;
            float sigma;
            if (geometry.Triangulate(ul_true, vl_true, ur_true, vr_true, &at_truth, &sigma)) {
              calib_error = (at_truth - truth).norm();
            }
          }
        }
        // How far the match lies from the left pixel's epipolar curve (the believed calibration).
        double epipolar_px = std::nan("");
        Eigen::Vector2d on_curve, tangent;
        if (geometry.RightCurveNear(p.u, p.v, p.u_right, p.v_right, &on_curve, &tangent)) {
          epipolar_px = (on_curve - Eigen::Vector2d(p.u_right, p.v_right)).norm();
        }
        std::fprintf(stderr, "epi %.3f map %d u %.2f v %.2f id %d step %d has %d est %.3f %.3f %.3f truth %.3f %.3f %.3f score %.2f "
                     "rock_px %.1f ur %.3f vr %.3f ul_true %.3f vl_true %.3f ur_true %.3f vr_true %.3f err %.4f calib_err %.4f "
                     "range %.3f sigma %.4f\n", epipolar_px, i, p.u,
                     p.v, render.left.id.at<int>(v, u), p.step_px, p.has_xyz, p.p_left_m.x(), p.p_left_m.y(),
                     p.p_left_m.z(), truth.x(), truth.y(), truth.z(), p.score, rock_distance.at<float>(v, u), p.u_right,
                     p.v_right, ul_true, vl_true, ur_true, vr_true, (p.p_left_m - truth).norm(), calib_error, truth.norm(),
                     p.range_sigma_m);
      }
      Eigen::Vector3f t;
      if (!p.has_xyz || !TruthFor(render.left, p, &t)) continue;
      const double error = (p.p_left_m - t).norm(), range = t.norm();
      ++row.points;
      errors.push_back(error);
      if (range >= 0.4 && range <= 0.6) errors_half.push_back(error);
      if (range <= eval.lookahead_m) {
        ++row.points_in_lookahead;
        result.max_error_in_lookahead_m = std::max(result.max_error_in_lookahead_m, error);
        if (error > eval.bad_error_m) {
          ++row.bad_in_lookahead;
          result.bad_at_outline_in_lookahead += OnSurfaceWithinOnePixel(render.left, p, eval.bad_error_m);
        }
      }
    }
    // The surface the planners and the console use: the mesh over the points, where a triangle
    // spanning a depth jump has been cut (so a rock's hole-free interior counts, its outline's
    // leap to the ground does not).
    cv::Mat mesh_covered = covered.clone();
    const TerrainMesh mesh = BuildTerrainMesh(*map, MeshOptionsFor(map_options));
    cv::Mat mesh_pixel_counted(render.left.image.size(), CV_8UC1, cv::Scalar(0));
    for (const auto& t : mesh.triangles) {
      cv::Point corners[3];
      for (int k = 0; k < 3; ++k) {
        const TerrainPoint& q = map->points[mesh.vertices[t[k]]];
        corners[k] = cv::Point(static_cast<int>(std::lround(q.u)), static_cast<int>(std::lround(q.v)));
      }
      cv::fillConvexPoly(mesh_covered, corners, 3, cv::Scalar(1));
      CountMeshPixelsOff(render.left, map->points[mesh.vertices[t[0]]], map->points[mesh.vertices[t[1]]],
                         map->points[mesh.vertices[t[2]]], eval, &mesh_pixel_counted, &result.mesh_pixels_in_lookahead,
                         &result.mesh_pixels_off_in_lookahead);
    }
    // Interesting candidates, each marking the final step's neighbourhood around it.
    cv::Mat near_interesting(render.left.image.size(), CV_8UC1, cv::Scalar(0));
    for (std::uint32_t uv : map->interesting_uv) {
      const int u = static_cast<int>(uv & 0xffff), v = static_cast<int>(uv >> 16);
      cv::rectangle(near_interesting, cv::Point(u - reach, v - reach), cv::Point(u + reach, v + reach), cv::Scalar(1),
                    cv::FILLED);
    }
    const int width = render.left.image.cols, height = render.left.image.rows;
    const auto& area = map_options.search_area_fractions();
    const int ax0 = static_cast<int>(std::lround(area[0] * width)), ay0 = static_cast<int>(std::lround(area[1] * height));
    const int ax1 = static_cast<int>(std::lround(area[2] * width)), ay1 = static_cast<int>(std::lround(area[3] * height));
    // Seen whole by both cameras: the window fits in the left image, the point projects inside the
    // right image with room for the window, and the right camera's own truth there is this point.
    auto seen_by_both = [&](int u, int v) {
      if (u < half_window || v < half_window || u >= width - half_window || v >= height - half_window) return false;
      const cv::Vec3f t = render.left.points_cam_m.at<cv::Vec3f>(v, u);
      const Eigen::Vector3d p_right = T_right_left * Eigen::Vector3d(t[0], t[1], t[2]);
      if (p_right.z() <= 0.0) return false;
      const Eigen::Vector2d m = true_rig.right.Project(p_right);
      const int ur = static_cast<int>(std::lround(m.x())), vr = static_cast<int>(std::lround(m.y()));
      if (ur < half_window || vr < half_window || ur >= width - half_window || vr >= height - half_window) return false;
      const float right_range = render.right.range_m.at<float>(vr, ur);
      return std::isfinite(right_range) && std::abs(right_range - p_right.norm()) <= 0.01 + 0.03 * p_right.norm();
    };
    cv::Mat unseen_mask(render.left.image.size(), CV_8UC1, cv::Scalar(0));  // uncovered, not seen by both
    // A rock's interior: half the final step or more inside its outline. A map whose points lie a
    // step apart, each with its window on the rock, cannot be asked to place the strip outside.
    const cv::Mat outline_distance = OutlineDistance(render.left.id);
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        if (render.left.id.at<int>(v, u) <= 0) continue;
        const float range = render.left.range_m.at<float>(v, u);
        if (!(range <= eval.lookahead_m)) continue;
        ++row.rock_pixels;
        rock_covered += covered.at<unsigned char>(v, u);
        const bool interior = outline_distance.at<float>(v, u) >= static_cast<float>(reach);
        if (mesh_covered.at<unsigned char>(v, u)) {
          ++row.rock_mesh_covered;
          interior_seen += interior;
          interior_covered += interior;
        } else if (!seen_by_both(u, v)) {
          ++row.unseen;
          unseen_mask.at<unsigned char>(v, u) = 1;
        } else {
          interior_seen += interior;
          if (u < ax0 || v < ay0 || u >= ax1 || v >= ay1) {
            ++row.outside_area;
          } else if (near_interesting.at<unsigned char>(v, u)) {
            ++row.unmatched;
          } else {
            ++row.not_interesting;
          }
        }
      }
    }
    if (!eval.dump_dir.empty()) WriteErrorPicture(render, *map, covered, mesh_covered, unseen_mask, eval, i);
  }
  std::vector<double> times, counts;
  std::size_t all_points = 0, rock_pixels = 0, rock_mesh_covered = 0, unseen = 0, outside_area = 0, unmatched = 0, not_interesting = 0;
  for (const StereoEvalMap& m : result.per_map) {
    result.points += m.points;
    result.points_in_lookahead += m.points_in_lookahead;
    result.bad_in_lookahead += m.bad_in_lookahead;
    result.maps_with_bad += m.bad_in_lookahead > 0;
    rock_pixels += m.rock_pixels;
    rock_mesh_covered += m.rock_mesh_covered;
    unseen += m.unseen;
    outside_area += m.outside_area;
    unmatched += m.unmatched;
    not_interesting += m.not_interesting;
    all_points += m.map_points;
    counts.push_back(static_cast<double>(m.map_points));
    times.push_back(m.time_ms);
  }
  result.median_error_m = Median(errors);
  result.median_error_at_half_m = Median(errors_half);
  result.rock_coverage = rock_pixels ? static_cast<double>(rock_covered) / rock_pixels : 0.0;
  result.rock_mesh_coverage = rock_pixels ? static_cast<double>(rock_mesh_covered) / rock_pixels : 0.0;
  if (rock_pixels) {
    const double n = static_cast<double>(rock_pixels);
    result.uncovered_unseen = unseen / n;
    result.uncovered_outside_area = outside_area / n;
    result.uncovered_unmatched = unmatched / n;
    result.uncovered_not_interesting = not_interesting / n;
  }
  if (rock_pixels > unseen) {
    result.rock_mesh_coverage_seen = static_cast<double>(rock_mesh_covered) / (rock_pixels - unseen);
    result.seen_interior_fraction = static_cast<double>(interior_seen) / (rock_pixels - unseen);
  }
  if (interior_seen) result.rock_mesh_coverage_seen_interior = static_cast<double>(interior_covered) / interior_seen;
  result.soil_fraction = all_points ? static_cast<double>(soil_points) / all_points : 0.0;
  result.median_time_ms = Median(times);
  result.median_points_per_map = Median(counts);
  return result;
}

}  // namespace rover
