#include "rover_server/sim/calibration_targets.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/sim_sky_camera.h"

namespace rover {
namespace {

// Coverage of a disc of `radius` by a sample `dist` from its centre, with an edge `width` wide.
double DiscCoverage(double dist, double radius, double width) {
  const double t = std::clamp((radius + 0.5 * width - dist) / width, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

}  // namespace

std::vector<Eigen::Vector3d> ChessboardCornersTarget(const ChessboardTarget& target) {
  std::vector<Eigen::Vector3d> corners;
  for (int r = 0; r < target.inner_rows; ++r) {
    for (int c = 0; c < target.inner_cols; ++c) corners.emplace_back(c * target.square_m, r * target.square_m, 0.0);
  }
  return corners;
}

std::vector<Eigen::Vector3d> DotCentersTarget(const DotGridTarget& target) {
  std::vector<Eigen::Vector3d> centers;
  for (int r = 0; r < target.rows; ++r) {
    for (int c = 0; c < target.cols; ++c) centers.emplace_back(c * target.spacing_m, r * target.spacing_m, 0.0);
  }
  return centers;
}

TargetRenderer::TargetRenderer(const CameraModel& camera, int supersample)
    : camera_(camera),
      supersample_(std::max(1, supersample)),
      rays_(std::make_unique<RayGrid>(RayGrid::FromCamera(camera, supersample_))) {}

TargetRenderer::~TargetRenderer() = default;

template <typename Paint>
cv::Mat TargetRenderer::RenderPlane(const Eigen::Isometry3d& T_cam_target, const TargetViewOptions& options,
                                    Paint paint) const {
  const int n = supersample_;
  const int w = camera_.width(), h = camera_.height();
  const Eigen::Isometry3d T_target_cam = T_cam_target.inverse();
  const Eigen::Vector3d normal_cam = T_cam_target.linear().col(2);
  const Eigen::Vector3d origin_target = T_target_cam.translation();
  const double plane_offset = normal_cam.dot(T_cam_target.translation());
  std::vector<float> fine(static_cast<std::size_t>(rays_->width()) * rays_->height());
  for (int i = 0; i < rays_->width() * rays_->height(); ++i) {
    const float* r = rays_->ray(i);
    const Eigen::Vector3d ray(r[0], r[1], r[2]);
    const double denom = normal_cam.dot(ray);
    double value = options.background_dn;
    if (std::abs(denom) > 1e-9) {
      const double t = plane_offset / denom;
      if (t > 0.0) {
        const Eigen::Vector3d q = origin_target + T_target_cam.linear() * (t * ray);
        // The footprint of one sub-ray on the target, for analytic edges of about its width.
        const double footprint_m = t * rays_->spacing_rad(i) / std::max(0.05, std::abs(denom));
        // A slightly uneven light across the target, as under lab lamps: cosine of incidence.
        const double shade = 0.8 + 0.2 * std::abs(denom);
        const double painted = paint(q.x(), q.y(), footprint_m);
        if (painted >= 0.0) value = options.black_dn + (options.white_dn - options.black_dn) * painted * shade;
      }
    }
    fine[i] = static_cast<float>(value);
  }
  std::vector<float> radiance(static_cast<std::size_t>(w) * h);
  BoxDownsample(fine.data(), w, h, n, radiance.data());
  cv::Mat image(h, w, CV_8UC1);
  std::seed_seq seq{static_cast<std::uint32_t>(options.noise_seed),
                    static_cast<std::uint32_t>(options.noise_seed >> 32)};
  std::mt19937 rng(seq);
  ExposeImage(radiance.data(), w * h, 0.0, 1.0, options.noise_sigma_dn, rng, image.ptr<std::uint8_t>());
  return image;
}

cv::Mat TargetRenderer::Render(const ChessboardTarget& target, const Eigen::Isometry3d& T_cam_target,
                               const TargetViewOptions& options) const {
  const double s = target.square_m;
  const double x_min = -s - target.margin_m, x_max = target.inner_cols * s + target.margin_m;
  const double y_min = -s - target.margin_m, y_max = target.inner_rows * s + target.margin_m;
  return RenderPlane(T_cam_target, options, [&](double x, double y, double footprint_m) -> double {
    if (x < x_min || x > x_max || y < y_min || y > y_max) return -1.0;  // off the board
    const bool in_squares = x >= -s && x <= target.inner_cols * s && y >= -s && y <= target.inner_rows * s;
    if (!in_squares) return 1.0;
    // Square (i, j) spans [i s, (i + 1) s); the corner at the origin is black-white diagonal.
    const double u = x / s, v = y / s;
    const long i = static_cast<long>(std::floor(u)), j = static_cast<long>(std::floor(v));
    const double fu = u - i, fv = v - j;
    const bool black = ((i + j) & 1) == 0;
    // Soften the colour within half a footprint of an edge between black and white (on top of
    // supersampling). Every edge between squares is one; the board's outline is one only where a
    // black square meets the white margin.
    const double edge = std::max(1e-9, 0.5 * footprint_m / s);
    const bool outline_left = i == -1, outline_right = i == target.inner_cols - 1;
    const bool outline_top = j == -1, outline_bottom = j == target.inner_rows - 1;
    const double far = 1e9;
    const double du = std::min(outline_left && !black ? far : fu, outline_right && !black ? far : 1.0 - fu);
    const double dv = std::min(outline_top && !black ? far : fv, outline_bottom && !black ? far : 1.0 - fv);
    const double mix = std::min(1.0, std::min(du, dv) / edge);
    const double inner = black ? 0.0 : 1.0;
    return 0.5 + (inner - 0.5) * mix;
  });
}

cv::Mat TargetRenderer::Render(const DotGridTarget& target, const Eigen::Isometry3d& T_cam_target,
                               const TargetViewOptions& options) const {
  const double x_min = -target.margin_m, x_max = (target.cols - 1) * target.spacing_m + target.margin_m;
  const double y_min = -target.margin_m, y_max = (target.rows - 1) * target.spacing_m + target.margin_m;
  return RenderPlane(T_cam_target, options, [&](double x, double y, double footprint_m) -> double {
    if (x < x_min || x > x_max || y < y_min || y > y_max) return -1.0;
    const double c = std::clamp(std::round(x / target.spacing_m), 0.0, target.cols - 1.0);
    const double r = std::clamp(std::round(y / target.spacing_m), 0.0, target.rows - 1.0);
    const double dist = std::hypot(x - c * target.spacing_m, y - r * target.spacing_m);
    return DiscCoverage(dist, 0.5 * target.dot_diameter_m, std::max(1e-6, footprint_m));
  });
}

StereoTargetRenderer::StereoTargetRenderer(const StereoRig& rig, int supersample)
    : rig_(rig), left_(rig.left, supersample), right_(rig.right, supersample) {}

StereoTargetView StereoTargetRenderer::Render(const ChessboardTarget& target, const Eigen::Isometry3d& T_leftcam_target,
                                              const TargetViewOptions& options) const {
  TargetViewOptions right_options = options;
  right_options.noise_seed = options.noise_seed * 0x100000001b3ull + 1;
  return {left_.Render(target, T_leftcam_target, options),
          right_.Render(target, rig_.T_rightcam_leftcam() * T_leftcam_target, right_options)};
}

StereoTargetView StereoTargetRenderer::Render(const DotGridTarget& target, const Eigen::Isometry3d& T_leftcam_target,
                                              const TargetViewOptions& options) const {
  TargetViewOptions right_options = options;
  right_options.noise_seed = options.noise_seed * 0x100000001b3ull + 1;
  return {left_.Render(target, T_leftcam_target, options),
          right_.Render(target, rig_.T_rightcam_leftcam() * T_leftcam_target, right_options)};
}

std::vector<Eigen::Isometry3d> SpreadTargetPoses(const StereoRig& rig, const std::vector<Eigen::Vector3d>& target_points,
                                                 int count, std::uint64_t seed, const TargetPoseSpread& spread) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> az(-spread.max_azimuth_rad, spread.max_azimuth_rad),
      el(-spread.max_elevation_rad, spread.max_elevation_rad), dist(spread.min_distance_m, spread.max_distance_m),
      tilt(-spread.max_tilt_rad, spread.max_tilt_rad);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : target_points) centre += p;
  centre /= std::max<std::size_t>(1, target_points.size());
  auto all_inside = [&](const CameraModel& camera, const Eigen::Isometry3d& T_cam_target) {
    for (const Eigen::Vector3d& p : target_points) {
      const Eigen::Vector3d q = T_cam_target * p;
      if (!(q.z() > 0.05)) return false;
      const Eigen::Vector2d px = camera.Project(q);
      if (px.x() < spread.margin_px || px.y() < spread.margin_px || px.x() > camera.width() - 1 - spread.margin_px ||
          px.y() > camera.height() - 1 - spread.margin_px) {
        return false;
      }
    }
    return true;
  };
  std::vector<Eigen::Isometry3d> poses;
  for (int tries = 0; tries < 200 * std::max(1, count) && static_cast<int>(poses.size()) < count; ++tries) {
    const double a = az(rng), e = el(rng);
    const Eigen::Vector3d dir(std::sin(a) * std::cos(e), std::sin(e), std::cos(a) * std::cos(e));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-e, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(0.5 * tilt(rng), Eigen::Vector3d::UnitZ()))
                     .toRotationMatrix();
    T.translation() = dist(rng) * dir - T.linear() * centre;
    if (!all_inside(rig.left, T) || !all_inside(rig.right, rig.T_rightcam_leftcam() * T)) continue;
    poses.push_back(T);
  }
  return poses;
}

SceneOverlay FloorDotMatOverlay(const FloorDotMat& mat) {
  SceneOverlay overlay;
  overlay.show_dot_mat = true;
  overlay.T_world_mat = mat.T_world_mat;
  overlay.mat_rows = mat.rows;
  overlay.mat_cols = mat.cols;
  overlay.mat_spacing_m = mat.spacing_m;
  overlay.mat_dot_diameter_m = mat.dot_diameter_m;
  overlay.mat_border_m = mat.border_m;
  return overlay;
}

std::vector<Eigen::Vector3d> FloorDotMatCentersWorld(const RenderScene& scene, const FloorDotMat& mat) {
  std::vector<Eigen::Vector3d> centers;
  const double c = std::cos(mat.T_world_mat.yaw_rad), s = std::sin(mat.T_world_mat.yaw_rad);
  for (int r = 0; r < mat.rows; ++r) {
    for (int k = 0; k < mat.cols; ++k) {
      const double u = (k - 0.5 * (mat.cols - 1)) * mat.spacing_m, v = (r - 0.5 * (mat.rows - 1)) * mat.spacing_m;
      const double x = mat.T_world_mat.x_m + c * u - s * v, y = mat.T_world_mat.y_m + s * u + c * v;
      centers.emplace_back(x, y, scene.RenderedGroundHeight(x, y));
    }
  }
  return centers;
}

cv::Mat RenderSkyCalibrationView(const SimSkyCamera& sky, const FloorDotMat& mat, std::uint64_t noise_seed) {
  return sky.Render(FloorDotMatOverlay(mat), noise_seed);
}

}  // namespace rover
