#include "rover_server/sim/stereo_renderer.h"

#include <cmath>
#include <random>
#include <string>

#include "common/geometry/pose2.h"
#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

void SetLens(proto::SimLensOptions* lens, double k1, double k2, double p1, double p2, double offset_x,
             double offset_y) {
  lens->set_horizontal_fov_deg(120.0);
  lens->set_k1(k1);
  lens->set_k2(k2);
  lens->set_p1(p1);
  lens->set_p2(p2);
  lens->set_k3(0.0);
  lens->set_principal_offset_x_px(offset_x);
  lens->set_principal_offset_y_px(offset_y);
}

bool Finite(std::initializer_list<double> values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

}  // namespace

proto::SimStereoOptions DefaultSimStereoOptions() {
  proto::SimStereoOptions o;
  o.set_width_px(512);
  o.set_height_px(486);
  o.set_subsample(2);
  // Two lenses of one make, each a little off-centre and slightly different, as a real pair is.
  SetLens(o.mutable_left_lens(), -0.20, 0.021, 2e-4, -1.5e-4, 3.0, -2.0);
  SetLens(o.mutable_right_lens(), -0.195, 0.0205, -1e-4, 1e-4, -2.0, 1.5);
  o.set_baseline_m(0.10);
  o.set_pitch_deg(-20.0);
  // Under the arm at the front of the 0.6 m body (front face at x = 0.30): the bottom rows see the
  // ground about 0.1 m ahead of the front wheels, between them.
  o.set_mount_forward_m(0.28);
  o.set_mount_lateral_m(0.0);
  o.set_mount_height_m(0.36);
  o.set_right_yaw_deg(0.4);
  o.set_right_pitch_deg(-0.2);
  o.set_right_roll_deg(0.15);
  o.set_noise_sigma_dn(1.0);
  o.set_gain_target_mean_dn(100.0);
  o.set_max_gain(1000.0);
  o.set_ambient(0.3);
  o.set_sky_radiance(0.45);
  o.set_noise_seed(1);
  o.set_capture_full_resolution(false);
  return o;
}

StatusOr<CameraModel> MakeSimLens(const proto::SimLensOptions& lens, int width_px, int height_px) {
  if (!Finite({lens.horizontal_fov_deg(), lens.k1(), lens.k2(), lens.p1(), lens.p2(), lens.k3(),
               lens.principal_offset_x_px(), lens.principal_offset_y_px()})) {
    return Status::Error("lens fields must be finite");
  }
  DistortionCoefficients d;
  d.k1 = lens.k1();
  d.k2 = lens.k2();
  d.p1 = lens.p1();
  d.p2 = lens.p2();
  d.k3 = lens.k3();
  StatusOr<CameraModel> camera = CameraModel::FromHorizontalFov(
      width_px, height_px, lens.horizontal_fov_deg(), d, lens.principal_offset_x_px(), lens.principal_offset_y_px());
  if (!camera.ok()) return camera.status();
  if (Status s = camera->ValidateInvertible(); !s.ok()) return s;
  return camera;
}

Status ValidateSimStereoOptions(const proto::SimStereoOptions& o) {
  if (o.width_px() < 16 || o.height_px() < 16 || o.width_px() > 8192 || o.height_px() > 8192) {
    return Status::Error("stereo width_px and height_px must be in [16, 8192]");
  }
  if (o.subsample() != 1 && o.subsample() != 2 && o.subsample() != 4) {
    return Status::Error("stereo subsample must be 1, 2 or 4 (thesis: 2)");
  }
  if (o.width_px() % o.subsample() != 0 || o.height_px() % o.subsample() != 0) {
    return Status::Error("stereo width_px and height_px must be multiples of subsample");
  }
  if (!Finite({o.baseline_m(), o.pitch_deg(), o.mount_forward_m(), o.mount_lateral_m(), o.mount_height_m(),
               o.right_yaw_deg(), o.right_pitch_deg(), o.right_roll_deg(), o.noise_sigma_dn(), o.gain_target_mean_dn(),
               o.max_gain(), o.ambient(), o.sky_radiance()})) {
    return Status::Error("stereo options must be finite");
  }
  if (!(o.baseline_m() > 0.0 && o.baseline_m() <= 1.0)) return Status::Error("stereo baseline_m must be in (0, 1]");
  if (!(o.pitch_deg() >= -90.0 && o.pitch_deg() <= 90.0)) return Status::Error("stereo pitch_deg must be in [-90, 90]");
  if (!(o.mount_height_m() > 0.0 && o.mount_height_m() < 3.0)) {
    return Status::Error("stereo mount_height_m must be in (0, 3) m");
  }
  for (double deg : {o.right_yaw_deg(), o.right_pitch_deg(), o.right_roll_deg()}) {
    if (std::abs(deg) > 10.0) return Status::Error("stereo right_*_deg misalignments must be within 10 deg");
  }
  if (o.noise_sigma_dn() < 0.0 || o.noise_sigma_dn() > 50.0) {
    return Status::Error("stereo noise_sigma_dn must be in [0, 50]");
  }
  if (!(o.gain_target_mean_dn() > 0.0 && o.gain_target_mean_dn() <= 255.0)) {
    return Status::Error("stereo gain_target_mean_dn must be in (0, 255]");
  }
  if (!(o.max_gain() > 0.0)) return Status::Error("stereo max_gain must be > 0");
  if (o.ambient() < 0.0 || o.ambient() > 10.0 || o.sky_radiance() < 0.0 || o.sky_radiance() > 10.0) {
    return Status::Error("stereo ambient and sky_radiance must be in [0, 10]");
  }
  for (const auto* lens : {&o.left_lens(), &o.right_lens()}) {
    StatusOr<CameraModel> camera = MakeSimLens(*lens, static_cast<int>(o.width_px()), static_cast<int>(o.height_px()));
    if (!camera.ok()) {
      return Status::Error(std::string(lens == &o.left_lens() ? "left_lens: " : "right_lens: ") +
                           camera.status().message());
    }
  }
  return Status::Ok();
}

StatusOr<StereoRig> MakeSimStereoRig(const proto::SimStereoOptions& o) {
  if (Status s = ValidateSimStereoOptions(o); !s.ok()) return s;
  const int w = static_cast<int>(o.width_px()), h = static_cast<int>(o.height_px());
  StereoRig rig;
  rig.left = *MakeSimLens(o.left_lens(), w, h);
  rig.right = *MakeSimLens(o.right_lens(), w, h);
  // The right camera in the left camera's frame: baseline along x (to the right), misaligned by
  // yaw (about y, down), pitch (about x) and roll (about z).
  const Eigen::Matrix3d R_left_right = (Eigen::AngleAxisd(DegToRad(o.right_yaw_deg()), Eigen::Vector3d::UnitY()) *
                                        Eigen::AngleAxisd(DegToRad(o.right_pitch_deg()), Eigen::Vector3d::UnitX()) *
                                        Eigen::AngleAxisd(DegToRad(o.right_roll_deg()), Eigen::Vector3d::UnitZ()))
                                           .toRotationMatrix();
  const Eigen::Vector3d t_left_right(o.baseline_m(), 0.0, 0.0);
  rig.R_right_left = R_left_right.transpose();
  rig.T_right_left_m = -R_left_right.transpose() * t_left_right;
  // Camera axes in the rover frame: z forward and pitched, x to the rover's right, y = z cross x.
  const double pitch = DegToRad(o.pitch_deg());
  const Eigen::Vector3d z_cam(std::cos(pitch), 0.0, std::sin(pitch));
  const Eigen::Vector3d x_cam(0.0, -1.0, 0.0);
  Eigen::Matrix3d R_rover_cam;
  R_rover_cam << x_cam, z_cam.cross(x_cam), z_cam;
  rig.T_rover_leftcam.linear() = R_rover_cam;
  rig.T_rover_leftcam.translation() =
      Eigen::Vector3d(o.mount_forward_m(), o.mount_lateral_m() + 0.5 * o.baseline_m(), o.mount_height_m());
  return rig;
}

StereoRenderer::StereoRenderer(std::shared_ptr<RenderScene> scene, const proto::SimStereoOptions& options,
                               StereoRig full)
    : scene_(std::move(scene)),
      options_(options),
      rig_full_(std::move(full)),
      rig_subsampled_(rig_full_.Scaled(1.0 / options.subsample())) {
  subsampled_grids_[0] = std::make_unique<RayGrid>(RayGrid::FromCamera(rig_subsampled_.left));
  subsampled_grids_[1] = std::make_unique<RayGrid>(RayGrid::FromCamera(rig_subsampled_.right));
}

StereoRenderer::~StereoRenderer() = default;

StatusOr<std::unique_ptr<StereoRenderer>> StereoRenderer::Create(std::shared_ptr<RenderScene> scene,
                                                                 const proto::SimStereoOptions& options) {
  if (!scene) return Status::Error("StereoRenderer needs a scene");
  StatusOr<StereoRig> rig = MakeSimStereoRig(options);
  if (!rig.ok()) return rig.status();
  return std::unique_ptr<StereoRenderer>(new StereoRenderer(std::move(scene), options, *rig));
}

StatusOr<std::unique_ptr<StereoRenderer>> StereoRenderer::Create(const SimWorld& world,
                                                                 const proto::SimStereoOptions& options) {
  if (Status s = ValidateSimStereoOptions(options); !s.ok()) return s;
  return Create(std::make_shared<RenderScene>(world), options);
}

const RayGrid& StereoRenderer::Grid(StereoResolution resolution, int camera) const {
  if (resolution == StereoResolution::kSubsampled || options_.subsample() == 1) return *subsampled_grids_[camera];
  std::call_once(full_grids_once_, [this] {
    full_grids_[0] = std::make_unique<RayGrid>(RayGrid::FromCamera(rig_full_.left));
    full_grids_[1] = std::make_unique<RayGrid>(RayGrid::FromCamera(rig_full_.right));
  });
  return *full_grids_[camera];
}

void StereoRenderer::RenderView(const RayGrid& grid, const Eigen::Isometry3d& T_world_cam, std::uint64_t seed,
                                SimCameraView* view) const {
  const int w = grid.width(), h = grid.height();
  view->image.create(h, w, CV_8UC1);
  view->points_cam_m.create(h, w, CV_32FC3);
  view->range_m.create(h, w, CV_32FC1);
  view->id.create(h, w, CV_32SC1);
  view->T_world_cam = T_world_cam;
  std::vector<float> radiance(static_cast<std::size_t>(w) * h);
  TraceOutput out;
  out.radiance = radiance.data();
  out.range_m = view->range_m.ptr<float>();
  out.points_cam_m = view->points_cam_m.ptr<float>();
  out.id = view->id.ptr<std::int32_t>();
  Lighting lighting;
  lighting.ambient = static_cast<float>(options_.ambient());
  lighting.sky_radiance = static_cast<float>(options_.sky_radiance());
  scene_->Trace(grid, T_world_cam, lighting, nullptr, out);
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)};
  std::mt19937 rng(seq);
  view->gain = ExposeImage(radiance.data(), w * h, options_.gain_target_mean_dn(), options_.max_gain(),
                           options_.noise_sigma_dn(), rng, view->image.ptr<std::uint8_t>());
}

void StereoRenderer::Render(const Eigen::Isometry3d& T_world_rover, StereoResolution resolution,
                            std::uint64_t noise_seed, StereoRender* out) const {
  const StereoRig& r = rig(resolution);
  out->T_world_rover = T_world_rover;
  out->resolution = resolution;
  RenderView(Grid(resolution, 0), T_world_rover * r.T_rover_leftcam, StreamSeed(noise_seed, 0), &out->left);
  RenderView(Grid(resolution, 1), T_world_rover * r.T_rover_rightcam(), StreamSeed(noise_seed, 1), &out->right);
}

StereoRender StereoRenderer::Render(const Eigen::Isometry3d& T_world_rover, StereoResolution resolution,
                                    std::uint64_t noise_seed) const {
  StereoRender out;
  Render(T_world_rover, resolution, noise_seed, &out);
  return out;
}

}  // namespace rover
