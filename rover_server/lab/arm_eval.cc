#include "rover_server/lab/arm_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <random>
#include <sstream>


#include "common/geometry/pose2.h"
#include "rover_server/manipulation/arm_controller.h"
#include "rover_server/manipulation/hand_eye.h"
#include "rover_server/manipulation/manipulation_options.h"
#include "rover_server/manipulation/routines.h"
#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/sim_arm.h"
#include "rover_server/sim/sim_drive.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

std::string Fmt(const char* format, double a = 0, double b = 0, double c = 0, double d = 0) {
  char text[320];
  std::snprintf(text, sizeof(text), format, a, b, c, d);
  return text;
}

double Uniform(std::mt19937_64& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

// The thesis's own success rates (4.7) beside ours.
double ThesisRate(const std::string& routine) {
  if (routine == "acquire" || routine == "trench") return 0.75;
  if (routine == "abrade") return 0.60;
  return 0.95;  // image, deploy
}

// ---------------------------------------------------------------------------------------------
// The simulated rover of one trial.

// The arm as the routines see it, noting the truth at the moments the evaluation judges: what
// the micro-camera's central ray met when it took its picture, the tool force when the abrader
// was switched on.
class RecordingArm : public ArmInterface {
 public:
  RecordingArm(SimArm* arm, const SimWorld* world) : arm_(arm), world_(world) {}
  ArmMotionResult MoveTo(const JointAngles& target) override { return arm_->MoveTo(target); }
  JointAngles ReadJoints() const override { return arm_->ReadJoints(); }
  void Stop() override { arm_->Stop(); }
  Status SetGripperOpen(bool open) override { return arm_->SetGripperOpen(open); }
  Status SetAbraderOn(bool on) override {
    if (on) abrader_force_n.push_back(arm_->TipForceWorldN().norm());
    return arm_->SetAbraderOn(on);
  }
  StatusOr<cv::Mat> CaptureMicroImage() override {
    const ToolPose cam = arm_->ToolInWorld(ArmTool::kMicroCamera);
    std::uint32_t hit = 0;
    for (double s = 0.0; s <= 0.3; s += 0.0005) {
      const Eigen::Vector3d p = cam.position_m + s * cam.pointing;
      std::uint32_t id = 0;
      if (p.z() <= world_->SurfaceHeight(p.x(), p.y(), &id)) {
        hit = id;
        break;
      }
    }
    image_hits.push_back(hit);
    return arm_->CaptureMicroImage();
  }
  std::vector<std::uint32_t> image_hits;   // rock id (0: soil) under the view's centre, per picture
  std::vector<double> abrader_force_n;     // true tool force at each switch-on

 private:
  SimArm* arm_;
  const SimWorld* world_;
};

class RecordingTray : public InstrumentTrayInterface {
 public:
  explicit RecordingTray(SimInstrumentTray* tray) : tray_(tray) {}
  StatusOr<bool> MoveTo(double angle_rad) override {
    StatusOr<bool> r = tray_->MoveTo(angle_rad);
    if (r.ok() && *r) touched.push_back(tray_->ContactId().value_or(0));
    return r;
  }
  double AngleRad() const override { return tray_->AngleRad(); }
  std::vector<std::uint32_t> touched;

 private:
  SimInstrumentTray* tray_;
};

constexpr double kStartX = 0.8, kStartY = 1.5;  // the rover's start in each trial's 3 x 3 m yard
constexpr std::uint32_t kSampleId = 1;

struct TrialSpec {
  double softness = 0.5;
  double relief_m = 0.0;
  Eigen::Vector2d sample_rover = Eigen::Vector2d::Zero();
  double radius_x = 0.02, radius_y = 0.02, radius_z = 0.015, embed = 0.003, yaw_deg = 0.0;
  double sun_az = 140, sun_el = 45;
  // Trench.
  TrenchRequest trench;
};

StatusOr<SimWorld> BuildWorld(const TrialSpec& s, bool with_sample) {
  proto::World w;
  w.set_name("arm_eval");
  w.set_size_x_m(3.0);
  w.set_size_y_m(3.0);
  w.set_base_softness(s.softness);
  w.set_start_x_m(kStartX);
  w.set_start_y_m(kStartY);
  if (s.relief_m > 0.0) {
    w.mutable_relief()->set_amplitude_m(s.relief_m);
    w.mutable_relief()->set_wavelength_m(2.5);
  }
  w.mutable_sun()->set_azimuth_deg(s.sun_az);
  w.mutable_sun()->set_elevation_deg(s.sun_el);
  if (with_sample) {
    auto* r = w.add_rocks();
    r->set_id(kSampleId);
    r->set_x_m(kStartX + s.sample_rover.x());
    r->set_y_m(kStartY + s.sample_rover.y());
    r->set_radius_x_m(s.radius_x);
    r->set_radius_y_m(s.radius_y);
    r->set_radius_z_m(s.radius_z);
    r->set_embed_m(s.embed);
    r->set_yaw_deg(s.yaw_deg);
    r->set_sample(true);
  }
  return SimWorld::FromProto(w);
}

// One simulated rover: world, clock, slipping drive, arm and tray (recorded), and the rover's own
// ArmController with the calibrated hand-eye transform.
struct TrialRover {
  std::unique_ptr<SimWorld> world;
  SimClock clock;
  std::unique_ptr<SimDrive> drive;
  std::unique_ptr<SimArm> arm;
  std::unique_ptr<SimInstrumentTray> tray;
  std::unique_ptr<RecordingArm> recording_arm;
  std::unique_ptr<RecordingTray> recording_tray;
  std::unique_ptr<ArmController> controller;

  Eigen::Isometry3d T_world_rover() const { return PoseOnTerrain(*world, *drive->TruePose()); }
};

std::unique_ptr<TrialRover> MakeRover(SimWorld world, const proto::SimArmOptions& arm_options, std::uint64_t seed,
                                      const proto::ManipulationOptions& manipulation, const Eigen::Isometry3d& T_rover_arm0) {
  auto r = std::make_unique<TrialRover>();
  r->world = std::make_unique<SimWorld>(std::move(world));
  proto::SimDriveOptions drive_options = DefaultSimDriveOptions();
  drive_options.set_seed(seed);
  r->drive = std::make_unique<SimDrive>(r->world.get(), &r->clock, drive_options, Pose2{kStartX, kStartY, 0.0});
  const SimWorld* w = r->world.get();
  const SimDrive* d = r->drive.get();
  // The body on its rocker-bogie, as the cameras see it: arm and cameras share one rover frame.
  RoverPoseProvider pose = [w, d] { return PoseOnTerrain(*w, *d->TruePose()); };
  proto::SimArmOptions a = arm_options;
  a.set_seed(seed + 1);
  r->arm = std::make_unique<SimArm>(r->world.get(), &r->clock, pose, a);
  r->tray = std::make_unique<SimInstrumentTray>(r->world.get(), &r->clock, pose, a);
  r->recording_arm = std::make_unique<RecordingArm>(r->arm.get(), r->world.get());
  r->recording_tray = std::make_unique<RecordingTray>(r->tray.get());
  ArmDevices devices;
  devices.arm = r->recording_arm.get();
  devices.strain = r->arm.get();
  devices.home = r->arm.get();
  devices.tray = r->recording_tray.get();
  devices.drive = r->drive.get();
  devices.clock = &r->clock;
  r->controller = std::make_unique<ArmController>(devices, manipulation);
  r->controller->SetHandEye(T_rover_arm0);
  return r;
}

// Where the cameras see the rock when they look at its centre (for the location error only).
Eigen::Vector3d SeenPointWorld(const RockModel& rock, const Eigen::Vector3d& camera_world) {
  const Eigen::Vector3d to = rock.center_m - camera_world;
  for (double s = 0.0; s <= 1.0; s += 2e-4) {
    if (rock.Contains(camera_world + s * to)) return camera_world + s * to;
  }
  return rock.center_m;
}

// Re-locates the sample after the deployment's drives: a fresh pair from where the rover truly
// is, and the operator points at the sample again (the thesis's operator watched each step too).
class OperatorTracker : public TargetTracker {
 public:
  OperatorTracker(TrialRover* rover, const StereoRenderer* renderer, const OperatorStereoLocator* locator,
                  Eigen::Vector3d target_world, std::uint64_t seed, StereoResolution resolution)
      : rover_(rover), renderer_(renderer), locator_(locator), target_world_(target_world), seed_(seed),
        resolution_(resolution) {}
  StatusOr<Eigen::Vector3d> Relocate(const Eigen::Vector3d&) override {
    const StereoRender render = renderer_->Render(rover_->T_world_rover(), resolution_, seed_ + frame_++);
    StatusOr<OperatorStereoLocator::Fix> fix = locator_->Locate(render, target_world_);
    if (!fix.ok()) return fix.status();
    return fix->p_rover_m;
  }

 private:
  TrialRover* rover_;
  const StereoRenderer* renderer_;
  const OperatorStereoLocator* locator_;
  Eigen::Vector3d target_world_;
  std::uint64_t seed_;
  StereoResolution resolution_;
  std::uint64_t frame_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Hand-eye calibration: the arm shows a fiducial on its end effector (the end effector's centre,
// A4 along x4) at a grid of poses in the cameras' view; the cameras triangulate it with the
// calibrated rig, the arm knows it from its homed forward kinematics; Umeyama fits the two.
// The renderer does not draw the arm, so the fiducial detector is simulated: the fiducial's true
// position projected through the true lenses, plus detector noise. Everything after the pixels is
// the rover's own (calibrated rig, homed joints).
struct HandEyeResult {
  Eigen::Isometry3d T_rover_arm0 = Eigen::Isometry3d::Identity();
  double rms_m = 0.0, error_m = 0.0, error_deg = 0.0;
  int poses = 0;
};

StatusOr<HandEyeResult> CalibrateHandEye(const StereoRig& true_rig, const OperatorStereoLocator& locator,
                                         const proto::SimArmOptions& arm_options, const proto::ManipulationOptions& manipulation,
                                         double noise_px, std::uint64_t seed) {
  TrialSpec flat;
  StatusOr<SimWorld> world = BuildWorld(flat, false);
  if (!world.ok()) return world.status();
  const Eigen::Isometry3d design = ToIsometry(manipulation.hand_eye().t_rover_arm0());
  std::unique_ptr<TrialRover> rover = MakeRover(std::move(world).value(), arm_options, seed, manipulation, design);
  ArmController& arm = *rover->controller;
  if (ArmStatus s = arm.Home({}); !s.ok()) return Status::Error("hand-eye: homing failed: " + s.message);
  std::mt19937_64 rng(seed * 31 + 7);
  std::normal_distribution<double> noise(0.0, noise_px);
  const Eigen::Vector3d fiducial4(arm.kinematics().constants().a4_m, 0.0, 0.0);
  std::vector<Eigen::Vector3d> p_arm0, p_cam;
  const Eigen::Isometry3d T_world_rover = rover->T_world_rover();
  const Eigen::Isometry3d T_world_left = T_world_rover * true_rig.T_rover_leftcam;
  const Eigen::Isometry3d T_world_right = T_world_rover * true_rig.T_rover_rightcam();
  for (double x : {0.45, 0.60, 0.75}) {
    for (double y : {-0.15, 0.0, 0.15}) {
      for (double z : {0.10, 0.22}) {
        if (ArmStatus s = arm.MoveTool(ArmTool::kGripperScoop, {x, y, z}, {0, 0, -1}, 0.0, {}); !s.ok()) continue;
        // The arm's belief, in its own frame 0.
        p_arm0.push_back(arm.kinematics().FrameTransforms(arm.JointsRad())[4] * fiducial4);
        // The truth, seen.
        const Eigen::Vector3d world_p = rover->arm->T_world_arm0() * (rover->arm->kinematics().FrameTransforms(rover->arm->TrueJoints())[4] * fiducial4);
        const Eigen::Vector3d in_l = T_world_left.inverse() * world_p, in_r = T_world_right.inverse() * world_p;
        const Eigen::Vector2d l = true_rig.left.Project(in_l) + Eigen::Vector2d(noise(rng), noise(rng));
        const Eigen::Vector2d r = true_rig.right.Project(in_r) + Eigen::Vector2d(noise(rng), noise(rng));
        if (in_l.z() <= 0 || in_r.z() <= 0 || !true_rig.left.InImage(l) || !true_rig.right.InImage(r)) {
          p_arm0.pop_back();
          continue;
        }
        StatusOr<Eigen::Vector3d> seen_rover = locator.Triangulate(l, r);
        if (!seen_rover.ok()) {
          p_arm0.pop_back();
          continue;
        }
        p_cam.push_back(*seen_rover);  // rover frame through the calibrated rig's mount
      }
    }
  }
  StatusOr<HandEyeFit> fit = FitHandEye(p_arm0, p_cam);
  if (!fit.ok()) return fit.status();
  HandEyeResult out;
  out.T_rover_arm0 = fit->T_cam_arm0;  // "camera" here is the rover frame the cameras measure in
  out.rms_m = fit->rms_residual_m;
  out.poses = fit->points;
  const Eigen::Isometry3d truth = rover->arm->T_rover_arm0();
  out.error_m = (out.T_rover_arm0.translation() - truth.translation()).norm();
  out.error_deg = RadToDeg(Eigen::AngleAxisd(out.T_rover_arm0.linear() * truth.linear().transpose()).angle());
  return out;
}

// ---------------------------------------------------------------------------------------------
// Trials.

TrialSpec DrawTrial(const std::string& routine, std::mt19937_64& rng) {
  TrialSpec s;
  s.softness = Uniform(rng, 0.05, 0.95);
  s.relief_m = Uniform(rng, 0.0, 0.01);
  s.sun_az = Uniform(rng, 0, 360);
  s.sun_el = Uniform(rng, 30, 70);
  // A sample as the yard's random fill makes them (world.cc): 2-6 cm across.
  const double a = 0.5 * Uniform(rng, 0.02, 0.06);
  s.radius_x = a;
  s.radius_y = a * Uniform(rng, 0.7, 1.0);
  s.radius_z = a * Uniform(rng, 0.55, 0.9);
  s.embed = s.radius_z * Uniform(rng, 0.1, 0.35);
  s.yaw_deg = Uniform(rng, 0, 180);
  if (routine == "deploy") {
    s.sample_rover = {Uniform(rng, 0.6, 1.2), Uniform(rng, -0.35, 0.35)};
  } else {
    s.sample_rover = {Uniform(rng, 0.48, 0.88), Uniform(rng, -0.28, 0.28)};
  }
  s.trench.x_m = Uniform(rng, 0.62, 0.82);
  s.trench.y_m = Uniform(rng, -0.2, 0.2);
  s.trench.length_m = Uniform(rng, 0.10, 0.20);
  s.trench.depth_m = Uniform(rng, 0.02, 0.06);
  s.softness = routine == "trench" ? Uniform(rng, 0.0, 1.0) : s.softness;
  return s;
}

struct TrialResult {
  bool success = false;
  std::string why;  // failure class
  double duration_s = 0.0;
  double excavated_m3 = 0.0, peak_microstrain = 0.0, digging_s = 0.0;
  std::optional<double> locate_error_m;
};

// The reason's first words, to count failures by kind.
std::string Class(const std::string& message) {
  std::string out = message.substr(0, message.find_first_of(":(0123456789"));
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out.empty() ? message.substr(0, 40) : out;
}

class Evaluator {
 public:
  Evaluator(const ArmEvalOptions& options, const StereoRig& true_rig, const StereoRig& calibrated,
            const proto::SimArmOptions& arm_options, const Eigen::Isometry3d& T_rover_arm0, StereoResolution resolution)
      : options_(options), true_rig_(true_rig), locator_(true_rig, calibrated), arm_options_(arm_options),
        T_rover_arm0_(T_rover_arm0), resolution_(resolution) {}

  // Draws a trial whose sample the routine can reach (judged on the design geometry and the true
  // sample, which is what "reachable" means; the routine itself gets only the located point).
  // `screened` is false when no draw passed the screen: the last draw is run anyway, and counted.
  TrialSpec Draw(const std::string& routine, std::mt19937_64& rng, bool* screened) const {
    TrialSpec s = DrawTrial(routine, rng);
    *screened = true;
    for (int k = 0; k < options_.max_draws; ++k) {
      if (k > 0) s = DrawTrial(routine, rng);
      StatusOr<SimWorld> world = BuildWorld(s, routine != "trench");
      if (!world.ok()) continue;
      std::unique_ptr<TrialRover> probe = MakeRover(std::move(world).value(), arm_options_, 1, options_.manipulation, T_rover_arm0_);
      ArmStatus check;
      if (routine == "trench") {
        check = CheckTrench(*probe->controller, s.trench);
      } else {
        const RockModel* rock = probe->world->FindRock(kSampleId);
        const Eigen::Isometry3d T = probe->T_world_rover();
        RoutineTarget t;
        t.p_rover_m = T.inverse() * SeenPointWorld(*rock, T * true_rig_.T_rover_leftcam.translation());
        t.sample_id = kSampleId;
        // Reachable with room for the fix's error: also 2 cm further out and 2 cm higher.
        Eigen::Vector3d out = t.p_rover_m;
        out.head<2>() += 0.02 * out.head<2>().normalized();
        for (const Eigen::Vector3d& p : {t.p_rover_m, out, Eigen::Vector3d(t.p_rover_m + Eigen::Vector3d(0, 0, 0.02))}) {
          RoutineTarget shifted = t;
          shifted.p_rover_m = p;
          check = routine == "acquire"  ? CheckAcquire(*probe->controller, shifted)
                  : routine == "image"  ? CheckImage(*probe->controller, shifted)
                  : routine == "abrade" ? CheckAbrade(*probe->controller, shifted)
                                        : CheckDeploy(*probe->controller, shifted);
          if (!check.ok()) break;
        }
        // The cameras must see it (an operator cannot designate what is out of view).
        const Eigen::Vector3d in_cam = (T * true_rig_.T_rover_leftcam).inverse() * rock->center_m;
        if (in_cam.z() <= 0.05 || !true_rig_.left.InImage(true_rig_.left.Project(in_cam))) continue;
      }
      if (check.ok()) return s;
    }
    *screened = false;
    return s;
  }

  // `fixed_bite_m` > 0: the trench's fixed pattern with that bite instead of the adaptive one.
  TrialResult Run(const std::string& routine, const TrialSpec& spec, std::uint64_t seed, double fixed_bite_m = 0.0) {
    TrialResult out;
    StatusOr<SimWorld> world = BuildWorld(spec, routine != "trench");
    if (!world.ok()) return Failed(&out, "world: " + world.status().message());
    proto::ManipulationOptions manipulation = options_.manipulation;
    const bool adaptive = fixed_bite_m <= 0.0;
    if (!adaptive) manipulation.mutable_trench()->set_fixed_bite_m(fixed_bite_m);
    std::unique_ptr<TrialRover> rover = MakeRover(std::move(world).value(), arm_options_, seed, manipulation, T_rover_arm0_);
    ArmController& arm = *rover->controller;
    // Power-up: the arm homes before anything else, as the server does at start-up.
    if (ArmStatus s = arm.Home({}); !s.ok()) return Failed(&out, "homing: " + s.message);
    if (routine == "trench") {
      TrenchRequest r = spec.trench;
      r.adaptive = adaptive;
      const RoutineOutcome o = DigTrench(arm, r, {});
      out.duration_s = o.result.duration_s();
      out.excavated_m3 = rover->arm->ExcavatedVolumeM3();
      out.peak_microstrain = o.result.peak_microstrain();
      out.digging_s = o.result.digging_s();
      if (!o.status.ok()) return Failed(&out, o.status.message);
      // The truth: the floor along the trench's centre line at the depth asked, ends excepted.
      const Eigen::Isometry3d T = rover->T_world_rover();
      const Eigen::Vector3d start(r.x_m, r.y_m, 0.0);
      const Eigen::Vector3d dir = TrenchDirection(arm, r);
      int stations = 0, deep = 0;
      for (double s = 0.02; s <= r.length_m - 0.02 + 1e-9; s += 0.005) {
        const Eigen::Vector3d p = T * (start + s * dir);
        const double lowered = rover->world->GroundHeight(p.x(), p.y()) - rover->arm->SoilSurfaceZ(p.x(), p.y());
        ++stations;
        deep += lowered >= r.depth_m - 0.005;
      }
      if (stations == 0 || deep < 0.9 * stations) {
        return Failed(&out, Fmt("trench too shallow (%.0f of %.0f stations at depth)", deep, stations));
      }
      out.success = true;
      return out;
    }
    // Locate the sample as the operator would.
    const RockModel* rock = rover->world->FindRock(kSampleId);
    const Eigen::Vector3d centre_world = rock->center_m;
    const StereoRenderer* renderer = Renderer(*rover->world);
    if (!renderer) return Failed(&out, "renderer");
    const StereoRender render = renderer->Render(rover->T_world_rover(), resolution_, seed);
    StatusOr<OperatorStereoLocator::Fix> fix = locator_.Locate(render, centre_world);
    if (!fix.ok()) return Failed(&out, "locating: " + fix.status().message());
    const Eigen::Isometry3d T = rover->T_world_rover();
    const Eigen::Vector3d seen = T.inverse() * SeenPointWorld(*rock, T * true_rig_.T_rover_leftcam.translation());
    out.locate_error_m = (fix->p_rover_m - seen).norm();
    RoutineTarget target;
    target.p_rover_m = fix->p_rover_m;
    target.sample_id = kSampleId;
    RoutineOutcome o;
    if (routine == "acquire") {
      o = AcquireAndCache(arm, target, {});
      out.duration_s = o.result.duration_s();
      if (!o.status.ok()) return Failed(&out, o.status.message);
      const auto ids = rover->arm->cache().sample_ids();
      if (std::find(ids.begin(), ids.end(), kSampleId) == ids.end()) return Failed(&out, "not in the cache");
    } else if (routine == "image") {
      o = ImageSample(arm, target, {});
      out.duration_s = o.result.duration_s();
      if (!o.status.ok()) return Failed(&out, o.status.message);
      if (o.micro_image.empty()) return Failed(&out, "no image returned");
      const auto& hits = rover->recording_arm->image_hits;
      if (hits.empty() || hits.back() != kSampleId) return Failed(&out, "the close-up's centre is not on the sample");
    } else if (routine == "abrade") {
      o = AbradeSample(arm, target, {});
      out.duration_s = o.result.duration_s();
      if (!o.status.ok()) return Failed(&out, o.status.message);
      const auto ids = rover->arm->AbradedRockIds();
      if (std::find(ids.begin(), ids.end(), kSampleId) == ids.end()) return Failed(&out, "abraded something else");
      const auto& band = options_.manipulation.abrade();
      const auto& f = rover->recording_arm->abrader_force_n;
      if (f.empty() || f.back() < band.force_min_n() - 0.5 || f.back() > band.force_max_n() + 0.5) {
        return Failed(&out, Fmt("true force %.1f N outside the band", f.empty() ? 0.0 : f.back()));
      }
    } else {  // deploy
      OperatorTracker tracker(rover.get(), renderer, &locator_, centre_world, seed * 97 + 5, resolution_);
      o = DeployInstrument(arm, target, &tracker, {});
      out.duration_s = o.result.duration_s();
      if (!o.status.ok()) return Failed(&out, o.status.message);
      const auto& touched = rover->recording_tray->touched;
      if (touched.empty() || touched.back() != kSampleId) return Failed(&out, "the instrument came down beside the sample");
    }
    out.success = true;
    return out;
  }

 private:
  static TrialResult Failed(TrialResult* out, const std::string& why) {
    out->success = false;
    out->why = why;
    return *out;
  }

  static Eigen::Vector3d TrenchDirection(const ArmController& arm, const TrenchRequest& r) {
    StatusOr<MicroArmJoints> q = arm.Solve(ArmTool::kGripperScoop, {r.x_m, r.y_m, 0.0}, {0, 0, -1}, 0.0);
    if (!q.ok()) return Eigen::Vector3d::UnitX();
    Eigen::Vector3d d = -(arm.T_rover_arm0().linear() * Eigen::Vector3d(std::cos((*q)[0]), std::sin((*q)[0]), 0.0));
    d.z() = 0.0;
    return d.normalized();
  }

  // The renderer for this trial's world (built per world: the scene is the world's).
  const StereoRenderer* Renderer(const SimWorld& world) {
    StatusOr<std::unique_ptr<StereoRenderer>> r = StereoRenderer::Create(world, DefaultSimStereoOptions());
    if (!r.ok()) return nullptr;
    renderer_ = std::move(r).value();
    return renderer_.get();
  }

  const ArmEvalOptions& options_;
  StereoRig true_rig_;
  OperatorStereoLocator locator_;
  proto::SimArmOptions arm_options_;
  Eigen::Isometry3d T_rover_arm0_;
  StereoResolution resolution_;
  std::unique_ptr<StereoRenderer> renderer_;
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
}

}  // namespace

StatusOr<ArmEvalReport> RunArmEval(const ArmEvalOptions& options) {
  auto log = [&](const std::string& line) {
    if (options.log) options.log(line);
  };
  ArmEvalReport report;
  report.seed = options.seed;
  report.trials_per_routine = options.trials;
  report.max_draws = options.max_draws;
  // The cameras as they really are, and as calibrated.
  StatusOr<StereoRig> full = MakeSimStereoRig(DefaultSimStereoOptions());
  if (!full.ok()) return full.status();
  const StereoRig true_rig = options.full_resolution ? *full : full->Scaled(1.0 / DefaultSimStereoOptions().subsample());
  const StereoResolution resolution = options.full_resolution ? StereoResolution::kFull : StereoResolution::kSubsampled;
  StatusOr<StereoCalibration> calibration = CalibrateStereoRig(true_rig, options.seed);
  if (!calibration.ok()) return calibration.status();
  report.stereo_calibration_rms_px = calibration->rms_px;
  report.stereo_calibration_views = calibration->views;
  log(Fmt("stereo calibration: %.0f views, rms %.3f px", calibration->views, calibration->rms_px));
  // The arm as it is really mounted: the design plus a mounting error.
  std::mt19937_64 rng(options.seed * 0x9e3779b97f4a7c15ull + 1);
  proto::SimArmOptions arm_options = DefaultSimArmOptions();
  const auto& design = options.manipulation.hand_eye().t_rover_arm0();
  arm_options.set_mount_x_m(design.x_m() + Uniform(rng, -1, 1) * options.mount_tolerance_m);
  arm_options.set_mount_y_m(design.y_m() + Uniform(rng, -1, 1) * options.mount_tolerance_m);
  arm_options.set_mount_z_m(design.z_m() + Uniform(rng, -1, 1) * options.mount_tolerance_m);
  arm_options.set_mount_yaw_deg(design.yaw_deg() + Uniform(rng, -1, 1) * options.mount_tolerance_deg);
  const OperatorStereoLocator locator(true_rig, calibration->rig);
  StatusOr<HandEyeResult> hand_eye =
      CalibrateHandEye(true_rig, locator, arm_options, options.manipulation, options.fiducial_noise_px, options.seed);
  if (!hand_eye.ok()) return hand_eye.status();
  report.hand_eye_rms_m = hand_eye->rms_m;
  report.hand_eye_error_m = hand_eye->error_m;
  report.hand_eye_error_deg = hand_eye->error_deg;
  report.hand_eye_poses = hand_eye->poses;
  log(Fmt("hand-eye: %.0f poses, rms %.1f mm; against the true mount %.1f mm, %.2f deg", hand_eye->poses, hand_eye->rms_m * 1e3,
          hand_eye->error_m * 1e3, hand_eye->error_deg));

  Evaluator evaluator(options, true_rig, calibration->rig, arm_options, hand_eye->T_rover_arm0, resolution);
  std::vector<double> locate_errors;
  double adaptive_m3 = 0.0, adaptive_s = 0.0, adaptive_dig_s = 0.0;
  std::vector<std::pair<TrialSpec, std::uint64_t>> trench_trials;
  for (const std::string& routine : options.routines) {
    RoutineEvalStats& stats = report.routines[routine];
    std::mt19937_64 draw(options.seed * 1000003 + std::hash<std::string>()(routine));
    for (int t = 0; t < options.trials; ++t) {
      bool screened = true;
      const TrialSpec spec = evaluator.Draw(routine, draw, &screened);
      if (options.shard_count > 1 && t % options.shard_count != options.shard_index) continue;
      if (!screened) ++stats.unscreened_draws;
      const std::uint64_t seed = options.seed * 100000 + static_cast<std::uint64_t>(t) * 11 + 3;
      const TrialResult r = evaluator.Run(routine, spec, seed);
      ++stats.trials;
      if (r.locate_error_m) locate_errors.push_back(*r.locate_error_m);
      if (r.why.rfind("locating", 0) == 0) ++report.locate_failures;
      if (r.success) {
        ++stats.successes;
        stats.total_duration_s += r.duration_s;
      } else {
        ++stats.failures[Class(r.why)];
        const std::string what =
            routine == "trench"
                ? Fmt(" (softness %.2f, %.1f cm deep, %.0f cm long", spec.softness, spec.trench.depth_m * 100, spec.trench.length_m * 100) +
                      Fmt(" from %.3f, %.3f)", spec.trench.x_m, spec.trench.y_m)
                : Fmt(" (softness %.2f, sample %.1f cm at %.2f, %.2f)", spec.softness, 200 * spec.radius_x, spec.sample_rover.x(),
                      spec.sample_rover.y());
        log(routine + Fmt(" trial %.0f failed: ", t) + r.why + what);
      }
      if (routine == "trench") {
        trench_trials.emplace_back(spec, seed);
        adaptive_m3 += r.excavated_m3;
        adaptive_s += r.duration_s;
        adaptive_dig_s += r.digging_s;
        report.trench_adaptive_peak_microstrain = std::max(report.trench_adaptive_peak_microstrain, r.peak_microstrain);
      }
    }
    log(routine + Fmt(": %.0f of %.0f", stats.successes, stats.trials));
  }
  if (!trench_trials.empty() && adaptive_s > 0) {
    // The baseline at equal peak strain: the fixed pattern with the deepest constant bite (in
    // 5 mm steps) whose peak strain over the same trials stays within the adaptive pattern's peak,
    // i.e. the best a fixed pattern does without loading the links more than the adaptive one did.
    struct FixedRun {
      double bite = 0, m3 = 0, s = 0, dig_s = 0, peak = 0;
      int successes = 0;
    };
    auto run_fixed = [&](double bite) {
      FixedRun f;
      f.bite = bite;
      for (const auto& [spec, seed] : trench_trials) {
        const TrialResult r = evaluator.Run("trench", spec, seed, bite);
        f.m3 += r.excavated_m3;
        f.s += r.duration_s;
        f.dig_s += r.digging_s;
        f.peak = std::max(f.peak, r.peak_microstrain);
        f.successes += r.success;
      }
      log(Fmt("trench fixed pattern, %.1f cm bites: %.1f cm^3/min, peak %.0f microstrain, %.0f succeeded", bite * 100,
              f.s > 0 ? f.m3 / f.s * 60e6 : 0.0, f.peak, f.successes));
      return f;
    };
    const double limit = report.trench_adaptive_peak_microstrain;
    const int n = static_cast<int>(trench_trials.size());
    auto within = [&](const FixedRun& f) { return f.peak <= limit && f.successes == n; };
    const auto& t = options.manipulation.trench();
    std::optional<FixedRun> best;
    FixedRun probe = run_fixed(t.fixed_bite_m());
    if (within(probe)) {
      best = probe;
      for (double b = t.fixed_bite_m() + 0.005; b <= t.max_bite_m() + 1e-9; b += 0.005) {
        FixedRun next = run_fixed(b);
        if (!within(next)) break;
        best = next;
      }
    } else {
      for (double b = t.fixed_bite_m() - 0.005; b >= t.min_bite_m() - 1e-9 && !best; b -= 0.005) {
        FixedRun next = run_fixed(b);
        if (within(next)) best = next;
      }
    }
    if (!best) best = probe;
    report.trench_fixed_bite_m = best->bite;
    report.trench_fixed_trials = n;
    report.trench_fixed_successes = best->successes;
    report.trench_fixed_peak_microstrain = best->peak;
    report.trench_adaptive_m3_per_min = adaptive_m3 / adaptive_s * 60.0;
    report.trench_fixed_m3_per_min = best->s > 0 ? best->m3 / best->s * 60.0 : 0.0;
    if (report.trench_fixed_m3_per_min > 0) {
      report.trench_volume_ratio_vs_fixed = report.trench_adaptive_m3_per_min / report.trench_fixed_m3_per_min;
    }
    if (adaptive_dig_s > 0 && best->dig_s > 0 && best->m3 > 0) {
      report.trench_digging_ratio_vs_fixed = (adaptive_m3 / adaptive_dig_s) / (best->m3 / best->dig_s);
    }
  }
  report.locate_error_median_m = Percentile(locate_errors, 0.5);
  report.locate_error_p95_m = Percentile(locate_errors, 0.95);
  return report;
}

std::string ArmEvalJson(const ArmEvalReport& r) {
  std::ostringstream out;
  out.precision(6);
  out << "{\"routines\": {";
  bool first = true;
  for (const auto& [name, s] : r.routines) {
    out << (first ? "" : ", ") << "\"" << name << "\": {\"success_rate\": " << s.success_rate()
        << ", \"mean_duration_s\": " << s.mean_duration_s() << ", \"trials\": " << s.trials
        << ", \"thesis_success_rate\": " << ThesisRate(name) << ", \"unscreened_draws\": " << s.unscreened_draws
        << ", \"failures\": {";
    bool f = true;
    for (const auto& [why, n] : s.failures) {
      std::string escaped;
      for (char c : why) escaped += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
      out << (f ? "" : ", ") << "\"" << escaped << "\": " << n;
      f = false;
    }
    out << "}}";
    first = false;
  }
  out << "}, \"trench_volume_ratio_vs_fixed\": " << r.trench_volume_ratio_vs_fixed
      << ", \"trench\": {\"adaptive_m3_per_min\": " << r.trench_adaptive_m3_per_min
      << ", \"fixed_m3_per_min\": " << r.trench_fixed_m3_per_min
      << ", \"adaptive_peak_microstrain\": " << r.trench_adaptive_peak_microstrain
      << ", \"fixed_peak_microstrain\": " << r.trench_fixed_peak_microstrain << ", \"fixed_bite_m\": " << r.trench_fixed_bite_m
      << ", \"digging_ratio_vs_fixed\": " << r.trench_digging_ratio_vs_fixed
      << ", \"fixed_success_rate\": " << (r.trench_fixed_trials ? double(r.trench_fixed_successes) / r.trench_fixed_trials : 0.0)
      << "}, \"calibration\": {\"stereo_rms_px\": " << r.stereo_calibration_rms_px << ", \"stereo_views\": " << r.stereo_calibration_views
      << ", \"hand_eye_rms_m\": " << r.hand_eye_rms_m << ", \"hand_eye_error_m\": " << r.hand_eye_error_m
      << ", \"hand_eye_error_deg\": " << r.hand_eye_error_deg << ", \"hand_eye_poses\": " << r.hand_eye_poses
      << "}, \"locate_error_m\": {\"median\": " << r.locate_error_median_m << ", \"p95\": " << r.locate_error_p95_m
      << ", \"failures\": " << r.locate_failures << "}, \"trials\": " << r.trials_per_routine << ", \"seed\": " << r.seed << "}\n";
  return out.str();
}

std::string ArmEvalText(const ArmEvalReport& r) {
  std::ostringstream out;
  out << Fmt("MicroArm-I routines, %.0f trials each, seed %.0f (simulated yard; targets located through the stereo cameras)\n",
             r.trials_per_routine, static_cast<double>(r.seed));
  char line[200];
  std::snprintf(line, sizeof(line), "%-10s %10s %10s %16s\n", "routine", "success", "thesis", "mean duration");
  out << line;
  for (const auto& [name, s] : r.routines) {
    std::snprintf(line, sizeof(line), "%-10s %9.1f%% %9.0f%% %14.1f s\n", name.c_str(), 100.0 * s.success_rate(),
                  100.0 * ThesisRate(name), s.mean_duration_s());
    out << line;
    for (const auto& [why, n] : s.failures) out << "             " << n << " x " << why << "\n";
    if (s.unscreened_draws > 0) {
      out << Fmt("             %.0f trial(s) found no reachable sample in %.0f draws and ran unscreened\n", s.unscreened_draws,
                 r.max_draws);
    }
  }
  if (r.trench_fixed_trials > 0) {
    out << Fmt("trench volume per minute: adaptive %.1f cm^3/min, fixed pattern (%.1f cm bites) %.1f cm^3/min, ratio %.2f\n",
               r.trench_adaptive_m3_per_min * 1e6, r.trench_fixed_bite_m * 100, r.trench_fixed_m3_per_min * 1e6,
               r.trench_volume_ratio_vs_fixed);
    out << Fmt("trench volume per minute of digging alone (passes, scratch): ratio %.2f\n", r.trench_digging_ratio_vs_fixed);
    out << Fmt("trench peak strain: adaptive %.0f, fixed %.0f microstrain (fixed pattern succeeded %.0f of %.0f)\n",
               r.trench_adaptive_peak_microstrain, r.trench_fixed_peak_microstrain, r.trench_fixed_successes, r.trench_fixed_trials);
  }
  out << Fmt("stereo calibration rms %.3f px (%.0f views); hand-eye rms %.1f mm over %.0f poses, ", r.stereo_calibration_rms_px,
             r.stereo_calibration_views, r.hand_eye_rms_m * 1e3, r.hand_eye_poses)
      << Fmt("%.1f mm / %.2f deg from the true mount\n", r.hand_eye_error_m * 1e3, r.hand_eye_error_deg);
  out << Fmt("located point vs the true visible point: median %.1f mm, 95%% %.1f mm; %.0f failed to locate\n",
             r.locate_error_median_m * 1e3, r.locate_error_p95_m * 1e3, r.locate_failures);
  return out.str();
}

}  // namespace rover
