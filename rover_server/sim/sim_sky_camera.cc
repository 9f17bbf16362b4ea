#include "rover_server/sim/sim_sky_camera.h"

#include <cmath>
#include <random>
#include <vector>

#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {

proto::SimSkyCameraOptions DefaultSimSkyCameraOptions() {
  proto::SimSkyCameraOptions o;
  o.set_width_px(640);
  o.set_height_px(480);
  auto* lens = o.mutable_lens();
  lens->set_horizontal_fov_deg(120.0);
  lens->set_k1(-0.20);
  lens->set_k2(0.021);
  lens->set_p1(1e-4);
  lens->set_p2(-1e-4);
  lens->set_principal_offset_x_px(2.0);
  lens->set_principal_offset_y_px(-1.5);
  o.set_height_m(3.5);
  o.set_center_over_yard(true);
  o.set_yaw_deg(0.0);
  o.set_supersample(2);
  o.set_noise_sigma_dn(1.5);
  o.set_gain(300.0);
  o.set_ambient(0.3);
  o.set_noise_seed(7);
  return o;
}

Status ValidateSimSkyCameraOptions(const proto::SimSkyCameraOptions& o) {
  if (o.width_px() < 16 || o.height_px() < 16 || o.width_px() > 4096 || o.height_px() > 4096) {
    return Status::Error("sky camera width_px and height_px must be in [16, 4096]");
  }
  if (!std::isfinite(o.height_m()) || !(o.height_m() > 0.5 && o.height_m() < 50.0)) {
    return Status::Error("sky camera height_m must be in (0.5, 50) m");
  }
  if (!std::isfinite(o.x_m()) || !std::isfinite(o.y_m()) || !std::isfinite(o.yaw_deg())) {
    return Status::Error("sky camera x_m, y_m and yaw_deg must be finite");
  }
  if (o.supersample() < 1 || o.supersample() > 4) return Status::Error("sky camera supersample must be in [1, 4]");
  if (!(o.noise_sigma_dn() >= 0.0 && o.noise_sigma_dn() <= 50.0)) {
    return Status::Error("sky camera noise_sigma_dn must be in [0, 50]");
  }
  if (!(o.gain() > 0.0 && std::isfinite(o.gain()))) return Status::Error("sky camera gain must be > 0");
  if (!(o.ambient() >= 0.0 && o.ambient() <= 10.0)) return Status::Error("sky camera ambient must be in [0, 10]");
  StatusOr<CameraModel> camera = MakeSimLens(o.lens(), static_cast<int>(o.width_px()), static_cast<int>(o.height_px()));
  if (!camera.ok()) return Status::Error("sky camera lens: " + camera.status().message());
  return Status::Ok();
}

SimSkyCamera::SimSkyCamera(const SimWorld& world, std::shared_ptr<RenderScene> scene,
                           const proto::SimSkyCameraOptions& options, CameraModel camera, PoseSource rover_pose)
    : world_(world),
      scene_(std::move(scene)),
      options_(options),
      camera_(std::move(camera)),
      rover_pose_(std::move(rover_pose)) {
  const double x = options.center_over_yard() ? 0.5 * world.size_x_m() : options.x_m();
  const double y = options.center_over_yard() ? 0.5 * world.size_y_m() : options.y_m();
  // Looking straight down: optical axis -z; yaw 0 puts image x along world +x, so image y (down
  // the image) runs along world -y and the image reads as a map with north up.
  const double yaw = DegToRad(options.yaw_deg());
  const Eigen::Vector3d x_cam(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d z_cam(0.0, 0.0, -1.0);
  Eigen::Matrix3d r;
  r << x_cam, z_cam.cross(x_cam), z_cam;
  T_world_cam_.linear() = r;
  T_world_cam_.translation() = Eigen::Vector3d(x, y, options.height_m());
  rays_ = std::make_unique<RayGrid>(RayGrid::FromCamera(camera_, static_cast<int>(options.supersample())));
}

SimSkyCamera::~SimSkyCamera() = default;

StatusOr<std::unique_ptr<SimSkyCamera>> SimSkyCamera::Create(const SimWorld& world, std::shared_ptr<RenderScene> scene,
                                                             const proto::SimSkyCameraOptions& options,
                                                             PoseSource rover_pose) {
  if (Status s = ValidateSimSkyCameraOptions(options); !s.ok()) return s;
  if (!scene) scene = std::make_shared<RenderScene>(world);
  StatusOr<CameraModel> camera =
      MakeSimLens(options.lens(), static_cast<int>(options.width_px()), static_cast<int>(options.height_px()));
  if (!camera.ok()) return camera.status();
  return std::unique_ptr<SimSkyCamera>(
      new SimSkyCamera(world, std::move(scene), options, *camera, std::move(rover_pose)));
}

SceneOverlay SimSkyCamera::DefaultOverlay(const std::optional<Eigen::Isometry3d>& T_world_rover) const {
  SceneOverlay overlay;
  if (T_world_rover) {
    overlay.show_rover = true;
    overlay.T_world_rover = *T_world_rover;
  }
  for (const auto& goal : world_.spec().goals()) overlay.goals_xy_m.emplace_back(goal.x_m(), goal.y_m());
  return overlay;
}

cv::Mat SimSkyCamera::Render(const SceneOverlay& overlay, std::uint64_t noise_seed) const {
  const int n = rays_->supersample();
  const int w = camera_.width(), h = camera_.height();
  std::vector<float> fine(static_cast<std::size_t>(rays_->width()) * rays_->height());
  TraceOutput out;
  out.radiance = fine.data();
  Lighting lighting;
  lighting.ambient = static_cast<float>(options_.ambient());
  lighting.sky_radiance = 0.0f;  // the camera looks down; nothing above the horizon is in view
  scene_->Trace(*rays_, T_world_cam_, lighting, &overlay, out);
  std::vector<float> radiance(static_cast<std::size_t>(w) * h);
  BoxDownsample(fine.data(), w, h, n, radiance.data());
  cv::Mat image(h, w, CV_8UC1);
  std::seed_seq seq{static_cast<std::uint32_t>(noise_seed), static_cast<std::uint32_t>(noise_seed >> 32), 0x5c1u};
  std::mt19937 rng(seq);
  ExposeImage(radiance.data(), w * h, 0.0, options_.gain(), options_.noise_sigma_dn(), rng, image.ptr<std::uint8_t>());
  return image;
}

StatusOr<cv::Mat> SimSkyCamera::Capture() {
  std::optional<Pose2> pose = rover_pose_ ? rover_pose_() : std::nullopt;
  std::optional<Eigen::Isometry3d> T_world_rover;
  if (pose) T_world_rover = PoseOnTerrain(world_, *pose);
  std::uint64_t frame;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    frame = frame_++;
  }
  return Render(DefaultOverlay(T_world_rover), options_.noise_seed() * 0x100000001b3ull + frame);
}

std::optional<Eigen::Vector2d> SimSkyCamera::WorldToPixel(const Eigen::Vector3d& p_world) const {
  const Eigen::Vector3d p_cam = T_world_cam_.inverse() * p_world;
  if (!(p_cam.z() > 1e-6)) return std::nullopt;
  const Eigen::Vector2d pixel = camera_.Project(p_cam);
  if (!camera_.InImage(pixel)) return std::nullopt;
  return pixel;
}

std::optional<Eigen::Vector3d> SimSkyCamera::PixelToGround(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector3d dir = T_world_cam_.linear() * camera_.Unproject(pixel).normalized();
  std::optional<double> t = scene_->IntersectGround(T_world_cam_.translation(), dir);
  if (!t) return std::nullopt;
  return Eigen::Vector3d(T_world_cam_.translation() + *t * dir);
}

Eigen::Vector3d SimSkyCamera::CrossCenterWorld(const Eigen::Isometry3d& T_world_rover) {
  return T_world_rover * Eigen::Vector3d(0.0, 0.0, lsr::kBodyTopZM);
}

}  // namespace rover
