#include "rover_server/sim/sim_arm.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>

#include "common/kinematics/micro_arm_ik.h"

namespace rover {
namespace {

constexpr double kAbrasionReachM = 0.003;    // abrader face this close to a rock works it
constexpr double kMaxPushN = 200.0;          // cap when no joint feels a push (singular pose)
constexpr double kCacheMouthDepthM = 0.15;   // the scoop counts as over the cache up to this high

bool Finite(double v) { return std::isfinite(v); }

std::string Deg(double rad) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", RadToDeg(rad));
  return buf;
}

// The rock's implicit ellipsoid value at a point: < 1 inside, 1 on the surface.
double Implicit(const RockModel& r, const Eigen::Vector3d& p) {
  const double dx = p.x() - r.center_m.x(), dy = p.y() - r.center_m.y();
  const double c = std::cos(r.yaw_rad), s = std::sin(r.yaw_rad);
  const double u = (c * dx + s * dy) / r.radii_m.x();
  const double v = (-s * dx + c * dy) / r.radii_m.y();
  const double w = (p.z() - r.center_m.z()) / r.radii_m.z();
  return u * u + v * v + w * w;
}

double SolidVolumeM3(const RockModel& r) {
  return 4.0 / 3.0 * kPi * r.radii_m.x() * r.radii_m.y() * r.radii_m.z();
}

double DistanceToSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-18), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

// Smooth value noise in [0, 1): a hashed lattice, bilinearly blended.
double Hash(std::int64_t ix, std::int64_t iy, std::uint64_t seed) {
  std::uint64_t z = seed ^ (static_cast<std::uint64_t>(ix) * 0x9e3779b97f4a7c15ull) ^
                    (static_cast<std::uint64_t>(iy) * 0xc2b2ae3d27d4eb4full);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);
}

double ValueNoise(double x, double y, double scale, std::uint64_t seed) {
  const double fx = x / scale, fy = y / scale;
  const double x0 = std::floor(fx), y0 = std::floor(fy);
  const double tx = fx - x0, ty = fy - y0;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const auto ix = static_cast<std::int64_t>(x0), iy = static_cast<std::int64_t>(y0);
  const double a = Hash(ix, iy, seed), b = Hash(ix + 1, iy, seed);
  const double c = Hash(ix, iy + 1, seed), d = Hash(ix + 1, iy + 1, seed);
  return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

SimArm::SimArm(SimWorld* world, SimClock* clock, RoverPoseProvider T_world_rover,
               const proto::SimArmOptions& options)
    : world_(world), clock_(clock), T_world_rover_(std::move(T_world_rover)), options_(options),
      excavation_(options.excavation_cell_m()),
      cache_(options.cache_volume_m3(), options.cache_packing_fraction()),
      noise_rng_(options.seed() ^ 0x6a09e667f3bcc909ull),
      image_rng_(options.seed() ^ 0xbb67ae8584caa73bull) {
  T_rover_arm0_ = Eigen::Translation3d(options_.mount_x_m(), options_.mount_y_m(), options_.mount_z_m()) *
                  Eigen::AngleAxisd(DegToRad(options_.mount_yaw_deg()), Eigen::Vector3d::UnitZ());
  std::mt19937_64 rng(options_.seed());
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < kArmJoints; ++i) {
    const auto& j = options_.joints(i);
    offset_rad_[i] = DegToRad(options_.encoder_offset_max_deg()) * unit(rng);
    home_center_rad_[i] = DegToRad(j.home_deg() + options_.home_window_bias_max_deg() * unit(rng));
    q_true_[i] = DegToRad(j.home_deg());
  }
}

JointAngles SimArm::Encoder(const JointAngles& q) const {
  JointAngles e;
  for (int i = 0; i < kArmJoints; ++i) e[i] = q[i] + offset_rad_[i] + FaultOffsetRad(i);
  return e;
}

double SimArm::FaultOffsetRad(int joint) const {
  if (!faults_ || !faults_->Active(proto::FAULT_ARM_ENCODER)) return 0.0;
  const auto& o = faults_->options();
  return static_cast<int>(o.arm_encoder_joint()) == joint + 1 ? DegToRad(o.arm_encoder_offset_deg()) : 0.0;
}

JointAngles SimArm::ReadJoints() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return Encoder(q_true_);
}

JointAngles SimArm::TrueJoints() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return q_true_;
}

JointAngles SimArm::EncoderOffsetsRad() const { return offset_rad_; }

void SimArm::Stop() { stop_generation_.fetch_add(1); }

Eigen::Isometry3d SimArm::T_world_arm0() const { return T_world_rover_() * T_rover_arm0_; }

ToolPose SimArm::ToolInWorld(ArmTool tool) const {
  const Eigen::Isometry3d t = T_world_arm0();
  const ToolPose local = kinematics_.Tool(tool, TrueJoints());
  return {t * local.position_m, t.linear() * local.pointing};
}

Eigen::Vector3d SimArm::TipForceWorldN() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return force_world_n_;
}

std::array<double, kArmJoints> SimArm::JointTorquesNm() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return torque_nm_;
}

double SimArm::SoilSurfaceZ(double x, double y) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return world_->GroundHeight(x, y) - excavation_.LoweringM(x, y);
}

double SimArm::ExcavatedVolumeM3() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return excavation_.removed_m3();
}

SampleCache SimArm::cache() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return cache_;
}

std::optional<std::uint32_t> SimArm::HeldSampleId() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!held_) return std::nullopt;
  return held_->id;
}

std::vector<std::uint32_t> SimArm::DroppedSampleIds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

bool SimArm::abrader_on() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return abrader_on_;
}

std::vector<std::uint32_t> SimArm::AbradedRockIds() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return abraded_;
}

std::array<double, 2> SimArm::ReadMicrostrain() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::normal_distribution<double> noise(0.0, options_.strain_noise_microstrain());
  const double limit = options_.strain_limit_microstrain();
  const double link2 = options_.link2_microstrain_per_n_m() * torque_nm_[1] + noise(noise_rng_);
  const double link3 = options_.link3_microstrain_per_n_m() * torque_nm_[2] + noise(noise_rng_);
  return {std::clamp(link2, -limit, limit), std::clamp(link3, -limit, limit)};
}

std::array<bool, kArmJoints> SimArm::ReadHomeSensors() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::array<bool, kArmJoints> on{};
  for (int i = 0; i < kArmJoints; ++i) {
    on[i] = std::abs(q_true_[i] - home_center_rad_[i]) <=
            0.5 * DegToRad(options_.joints(i).home_window_deg());
  }
  return on;
}

Eigen::Vector3d SimArm::PointInFrame4(const Probe& probe, double theta5) const {
  if (probe.is_wrist) return Eigen::Vector3d::Zero();
  return kinematics_.ToolInFrame4(probe.tool, theta5).position_m;
}

std::array<double, kArmJoints> SimArm::Torques(const JointAngles& q, const Eigen::Vector3d& p4,
                                               bool jaw_point, const Eigen::Vector3d& f_arm0) const {
  const Eigen::Matrix<double, 3, 5> j = jaw_point ? kinematics_.PositionJacobian(ArmTool::kGripperScoop, q)
                                                  : kinematics_.PointJacobian(q, p4);
  const Eigen::Matrix<double, 5, 1> tau = j.transpose() * f_arm0;
  std::array<double, kArmJoints> out{};
  for (int i = 0; i < kArmJoints; ++i) out[i] = tau(i);
  return out;
}

SimArm::Contact SimArm::Evaluate(const JointAngles& q, const JointAngles& q_next,
                                 const Eigen::Isometry3d& T_world_arm0) const {
  static const Probe kProbes[] = {{ArmTool::kGripperScoop, false},
                                  {ArmTool::kAbrader, false},
                                  {ArmTool::kMicroCamera, false},
                                  {ArmTool::kGripperScoop, true}};
  const auto t_now = kinematics_.FrameTransforms(q);
  const auto t_next = kinematics_.FrameTransforms(q_next);
  const Eigen::Matrix3d R_arm0_world = T_world_arm0.linear().transpose();
  const double stall = options_.max_joint_torque_n_m();
  auto max_abs = [](const std::array<double, kArmJoints>& t) {
    double m = 0.0;
    for (double v : t) m = std::max(m, std::abs(v));
    return m;
  };
  Contact c;
  for (const Probe& probe : kProbes) {
    const bool jaw_point = probe.tool == ArmTool::kGripperScoop && !probe.is_wrist;
    const Eigen::Vector3d p4_next = PointInFrame4(probe, q_next[4]);
    const Eigen::Vector3d p_now = T_world_arm0 * (t_now[4] * PointInFrame4(probe, q[4]));
    const Eigen::Vector3d p_next = T_world_arm0 * (t_next[4] * p4_next);
    const Eigen::Vector3d disp = p_next - p_now;
    const Eigen::Vector3d dir = disp.norm() > 1e-12 ? Eigen::Vector3d(disp.normalized())
                                                    : Eigen::Vector3d(-Eigen::Vector3d::UnitZ());
    const std::string name = probe.is_wrist ? std::string("wrist") : ArmToolName(probe.tool);
    // A rigid contact: the motors push until one stalls, the load along -dir on the probe.
    auto stall_against = [&](const std::string& what) {
      const Eigen::Vector3d unit_arm0 = R_arm0_world * (-dir);
      const auto tau_unit = Torques(q, p4_next, jaw_point, unit_arm0);
      const double m = max_abs(tau_unit);
      const double f = m > stall / kMaxPushN ? stall / m : kMaxPushN;
      c.blocked = true;
      c.why = "the " + name + " stalled against " + what;
      c.force_world_n = -dir * f;
      for (int i = 0; i < kArmJoints; ++i) c.torque_nm[i] = f * tau_unit[i];
    };
    const double surface_next =
        world_->GroundHeight(p_next.x(), p_next.y()) - excavation_.LoweringM(p_next.x(), p_next.y());
    if (probe.tool == ArmTool::kAbrader && !probe.is_wrist && options_.abrader_spring_travel_m() > 0.0) {
      // The sprung head: compression is how far the nominal face is inside the surface.
      double compression = 0.0;
      Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
      std::string what;
      for (const RockModel* rock : world_->RocksNear(p_next.x(), p_next.y(), 0.0)) {
        const double f_next = Implicit(*rock, p_next);
        if (f_next >= 1.0) continue;
        // Along the ray from the centre the implicit value grows as distance squared.
        const double inside = (p_next - rock->center_m).norm() * (1.0 / std::sqrt(std::max(f_next, 1e-12)) - 1.0);
        if (inside > compression) {
          compression = inside;
          normal = rock->NormalAt(p_next);
          what = "rock " + std::to_string(rock->id);
        }
      }
      if (p_next.z() < surface_next && surface_next - p_next.z() > compression) {
        compression = surface_next - p_next.z();
        normal = world_->GroundNormal(p_next.x(), p_next.y());
        what = "the ground";
      }
      if (compression <= 0.0) continue;
      if (compression > options_.abrader_spring_travel_m()) {
        // Bottomed out: rigid from here on, but backing off is free.
        if (disp.dot(normal) < 0.0) {
          stall_against(what);
          return c;
        }
        compression = options_.abrader_spring_travel_m();
      }
      const Eigen::Vector3d force = normal * (options_.abrader_spring_n_per_m() * compression);
      const auto tau = Torques(q_next, p4_next, false, R_arm0_world * force);
      const double m = max_abs(tau);
      if (m > stall) {
        stall_against(what);
        return c;
      }
      c.force_world_n += force;
      for (int i = 0; i < kArmJoints; ++i) c.torque_nm[i] += tau[i];
      continue;
    }
    for (const RockModel* rock : world_->RocksNear(p_next.x(), p_next.y(), 0.0)) {
      const double f_next = Implicit(*rock, p_next);
      if (f_next < 1.0 && f_next < Implicit(*rock, p_now) - 1e-12) {
        stall_against("rock " + std::to_string(rock->id));
        return c;
      }
    }
    if (!jaw_point) {
      if (p_next.z() < surface_next && p_next.z() < p_now.z()) {
        stall_against("the ground");
        return c;
      }
      continue;
    }
    // The scoop in soil: the soil around it, a scoop width out, sets how deep it is buried.
    double depth = 0.0;
    constexpr int kRing = 8;
    for (int k = 0; k < kRing; ++k) {
      const double a = 2.0 * kPi * k / kRing;
      const double x = p_next.x() + options_.scoop_width_m() * std::cos(a);
      const double y = p_next.y() + options_.scoop_width_m() * std::sin(a);
      const double surface = world_->GroundHeight(x, y) - excavation_.LoweringM(x, y);
      depth += std::max(0.0, surface - p_next.z()) / kRing;
    }
    // In air inside its own cut (above the floor it left), the scoop feels nothing.
    if (depth <= 0.0 || p_next.z() > surface_next + 1e-3) continue;
    // The face being cut: the soil just beyond the scoop's own cut (half a scoop width ahead, and a
    // grid cell more so the cut's jagged edge on the excavation grid cannot hide it), as far ahead
    // as the motion is horizontal (a vertical plunge meets the soil under the tip).
    Eigen::Vector2d ahead(p_next.x(), p_next.y());
    const Eigen::Vector2d horizontal(disp.x(), disp.y());
    if (horizontal.norm() > 1e-12) {
      ahead += horizontal / std::max(disp.norm(), 1e-12) * (0.5 * options_.scoop_width_m() + options_.excavation_cell_m());
    }
    const double face =
        std::max(0.0, world_->GroundHeight(ahead.x(), ahead.y()) - excavation_.LoweringM(ahead.x(), ahead.y()) - p_next.z());
    const double burial = options_.soil_burial_fraction();
    const double hardness = 1.0 - world_->Softness(p_next.x(), p_next.y());
    const double magnitude = (burial * depth + (1.0 - burial) * face) *
                             (options_.soil_resistance_base_n_per_m() + options_.soil_resistance_hardness_n_per_m() * hardness);
    const Eigen::Vector3d force = -dir * magnitude;
    auto tau = Torques(q_next, p4_next, jaw_point, R_arm0_world * force);
    const double m = max_abs(tau);
    if (m > stall) {
      const double scale = stall / m;
      c.blocked = true;
      c.why = "the scoop stalled in the soil";
      c.force_world_n = force * scale;
      for (int i = 0; i < kArmJoints; ++i) c.torque_nm[i] = tau[i] * scale;
      return c;
    }
    c.force_world_n += force;
    for (int i = 0; i < kArmJoints; ++i) c.torque_nm[i] += tau[i];
  }
  return c;
}

ArmMotionResult SimArm::MoveTo(const JointAngles& target_rad) {
  JointAngles target{};
  std::string limit_fault;
  for (int i = 0; i < kArmJoints; ++i) {
    if (!Finite(target_rad[i])) {
      ArmMotionResult r;
      r.reached = ReadJoints();
      r.fault = "joint " + std::to_string(i + 1) + ": target is not a number";
      return r;
    }
    const auto& j = options_.joints(i);
    const double lo = DegToRad(j.min_deg()), hi = DegToRad(j.max_deg());
    target[i] = target_rad[i] - offset_rad_[i] - FaultOffsetRad(i);
    if (target[i] < lo || target[i] > hi) {
      if (limit_fault.empty()) {
        limit_fault = "joint " + std::to_string(i + 1) + " stopped at its limit (" + Deg(lo) + " to " +
                      Deg(hi) + " deg)";
      }
      target[i] = std::clamp(target[i], lo, hi);
    }
  }
  return MoveTrue(target, limit_fault);
}

ArmMotionResult SimArm::MoveTrue(JointAngles target, const std::string& limit_fault) {
  const unsigned generation = stop_generation_.load();
  std::lock_guard<std::mutex> motion_lock(motion_mutex_);
  return MoveLocked(target, limit_fault, generation);
}

ArmMotionResult SimArm::MoveLocked(JointAngles target, const std::string& limit_fault,
                                   unsigned generation) {
  ArmMotionResult result;
  const Eigen::Isometry3d T_world_arm0 = this->T_world_arm0();
  const double pace = clock_->real_time_factor();
  const double dt = options_.step_s();
  while (true) {
    if (stop_generation_.load() != generation) {
      result.stopped = true;
      break;
    }
    JointAngles q, q_next;
    double jaw_floor;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      q = q_true_;
      jaw_floor = held_ ? jaw_floor_rad_ : -1e9;
    }
    // Coordinated: a straight line in joint space, the slowest joint at its speed limit, so
    // small moves keep the tool on a nearly straight path.
    JointAngles remaining{};
    double time_left = 0.0;
    for (int i = 0; i < kArmJoints; ++i) {
      const double goal = i == 4 ? std::max(target[i], jaw_floor) : target[i];
      remaining[i] = goal - q[i];
      time_left = std::max(time_left, std::abs(remaining[i]) / DegToRad(options_.joints(i).max_speed_deg_per_s()));
    }
    if (time_left < 1e-9) break;  // there
    const double step_time = std::min(dt, time_left);
    for (int i = 0; i < kArmJoints; ++i) q_next[i] = q[i] + remaining[i] * (step_time / time_left);
    const Contact contact = Evaluate(q, q_next, T_world_arm0);
    std::lock_guard<std::mutex> lock(mutex_);
    force_world_n_ = contact.force_world_n;
    torque_nm_ = contact.torque_nm;
    if (contact.blocked) {
      result.fault = contact.why;
      break;
    }
    q_true_ = q_next;
    // The scoop cuts the soil it passes through: the whole disc at every step while it is below
    // the ground. (Testing only the tip's own cell, already lowered by the previous step's disc,
    // left a level stroke cutting a disc only every disc radius, and the soil just ahead of it,
    // and a plunge where a stroke had passed, uncut.) Cut lowers only cells still above the tip.
    const Eigen::Vector3d tip =
        T_world_arm0 * kinematics_.Tool(ArmTool::kGripperScoop, q_next).position_m;
    if (tip.z() < world_->GroundHeight(tip.x(), tip.y())) {
      excavation_.Cut(*world_, tip.x(), tip.y(), 0.5 * options_.scoop_width_m(), tip.z());
    }
    if (pace > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(step_time / pace));
    clock_->Advance(step_time);
  }
  result.reached = ReadJoints();
  if (result.fault.empty() && !result.stopped) result.fault = limit_fault;
  return result;
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> SimArm::MouthWorld(const JointAngles& q) const {
  const Eigen::Isometry3d t = T_world_arm0() * kinematics_.FrameTransforms(q)[4];
  const auto& c = kinematics_.constants();
  return {t * Eigen::Vector3d(c.a4_m, 0, 0), t * Eigen::Vector3d(c.a4_m + c.l5_m, 0, 0)};
}

Status SimArm::SetGripperOpen(bool open) {
  const unsigned generation = stop_generation_.load();
  // Held for the whole of it: a grasp changes the world, which a move reads.
  std::lock_guard<std::mutex> motion_lock(motion_mutex_);
  JointAngles target = TrueJoints();
  const double l5 = kinematics_.constants().l5_m;
  if (!open) {
    // A sample lying in the open mouth is caught as the jaw closes.
    const auto [base, tip] = MouthWorld(target);
    const Eigen::Vector3d middle = 0.5 * (base + tip);
    bool removed = false;
    std::unique_lock<std::mutex> lock(mutex_);
    if (!held_) {
      for (const RockModel* rock : world_->RocksNear(middle.x(), middle.y(), 0.5 * l5)) {
        const double radius = rock->footprint_radius_m();
        if (!rock->sample || 2.0 * radius > options_.max_sample_diameter_m()) continue;
        if (DistanceToSegment(rock->center_m, base, tip) > radius + options_.grasp_tolerance_m()) continue;
        const double needed = std::asin(std::min(1.0, 2.0 * radius / l5));
        if (target[4] < needed) continue;  // the jaw was not open wide enough to take it in
        held_ = *rock;
        jaw_floor_rad_ = 0.9 * needed;
        removed = world_->RemoveRock(rock->id);
        break;
      }
    }
    lock.unlock();
    if (removed && on_rock_removed_) on_rock_removed_();
    target[4] = DegToRad(options_.gripper_closed_deg());
  } else {
    std::lock_guard<std::mutex> lock(mutex_);
    if (held_) {
      const auto [base, tip] = MouthWorld(target);
      const Eigen::Vector3d middle_rover = T_world_rover_().inverse() * (0.5 * (base + tip));
      const bool over_cache =
          std::hypot(middle_rover.x() - options_.cache_x_m(), middle_rover.y() - options_.cache_y_m()) <=
              options_.cache_radius_m() &&
          middle_rover.z() >= options_.cache_z_m() &&
          middle_rover.z() <= options_.cache_z_m() + kCacheMouthDepthM;
      if (over_cache) {
        if (Status s = cache_.Deposit(held_->id, SolidVolumeM3(*held_)); !s.ok()) {
          return Status::Error("sample kept in the gripper: " + s.message());
        }
      } else {
        dropped_.push_back(held_->id);
      }
      held_.reset();
    }
    target[4] = DegToRad(options_.gripper_open_deg());
  }
  const ArmMotionResult r = MoveLocked(target, "", generation);
  if (r.stopped) return Status::Error("the gripper was stopped before it finished");
  if (!r.fault.empty()) return Status::Error(r.fault);
  return Status::Ok();
}

Status SimArm::SetAbraderOn(bool on) {
  const ToolPose face = ToolInWorld(ArmTool::kAbrader);
  std::lock_guard<std::mutex> lock(mutex_);
  abrader_on_ = on;
  if (!on) return Status::Ok();
  for (const RockModel* rock : world_->RocksNear(face.position_m.x(), face.position_m.y(), kAbrasionReachM)) {
    const double reach = 1.0 + kAbrasionReachM / std::min({rock->radii_m.x(), rock->radii_m.y(), rock->radii_m.z()});
    if (Implicit(*rock, face.position_m) <= reach * reach &&
        std::find(abraded_.begin(), abraded_.end(), rock->id) == abraded_.end()) {
      abraded_.push_back(rock->id);
    }
  }
  return Status::Ok();
}

StatusOr<cv::Mat> SimArm::CaptureMicroImage() {
  const ToolPose cam = ToolInWorld(ArmTool::kMicroCamera);
  std::lock_guard<std::mutex> lock(mutex_);
  auto surface_at = [&](double x, double y, std::uint32_t* rock_id) {
    const double soil = world_->GroundHeight(x, y) - excavation_.LoweringM(x, y);
    std::uint32_t id = 0;
    const double top = world_->SurfaceHeight(x, y, &id);
    if (id != 0 && top > soil) {
      *rock_id = id;
      return top;
    }
    *rock_id = 0;
    return soil;
  };
  // March along the view until the ray goes under the surface.
  constexpr double kMarchM = 0.001;
  std::optional<Eigen::Vector3d> hit;
  for (double s = 0.0; s <= options_.micro_camera_max_range_m(); s += kMarchM) {
    const Eigen::Vector3d p = cam.position_m + s * cam.pointing;
    std::uint32_t id;
    if (p.z() <= surface_at(p.x(), p.y(), &id)) {
      hit = p;
      break;
    }
  }
  if (!hit) {
    return Status::Error("micro-camera: no surface within " +
                         std::to_string(options_.micro_camera_max_range_m()) + " m of the lens");
  }
  // Image axes across the view; the patch is the surface under a square centred on the hit.
  Eigen::Vector3d u = cam.pointing.cross(Eigen::Vector3d::UnitZ());
  if (u.norm() < 1e-6) u = cam.pointing.cross(Eigen::Vector3d::UnitX());
  u.normalize();
  const Eigen::Vector3d v = cam.pointing.cross(u).normalized();
  const int n = static_cast<int>(options_.micro_image_size_px());
  const double field = options_.micro_image_field_m();
  const Eigen::Vector3d sun = world_->SunDirection();
  const std::uint64_t soil_seed = world_->spec().random().seed() * 0x2545f4914f6cdd1dull + 17;
  std::normal_distribution<double> sensor(0.0, 2.0);
  cv::Mat image(n, n, CV_8UC3);
  for (int row = 0; row < n; ++row) {
    for (int col = 0; col < n; ++col) {
      const Eigen::Vector3d p = *hit + ((col + 0.5) / n - 0.5) * field * u + ((row + 0.5) / n - 0.5) * field * v;
      std::uint32_t id = 0;
      const double z = surface_at(p.x(), p.y(), &id);
      double albedo, grain;
      Eigen::Vector3d normal;
      Eigen::Vector3d tint;  // B, G, R
      if (const RockModel* rock = id ? world_->FindRock(id) : nullptr) {
        grain = 0.55 * ValueNoise(p.x(), p.y(), rock->texture_scale_m, rock->texture_seed) +
                0.45 * ValueNoise(p.x(), p.y(), 0.25 * rock->texture_scale_m, rock->texture_seed + 1);
        albedo = rock->albedo;
        normal = rock->NormalAt({p.x(), p.y(), z});
        tint = {0.80, 0.86, 1.0};
      } else {
        grain = 0.5 * ValueNoise(p.x(), p.y(), 0.0015, soil_seed) + 0.5 * ValueNoise(p.x(), p.y(), 0.0004, soil_seed + 1);
        albedo = world_->soil_albedo() * (excavation_.LoweringM(p.x(), p.y()) > 0.002 ? 0.8 : 1.0);
        normal = world_->GroundNormal(p.x(), p.y());
        tint = {0.55, 0.72, 1.0};
      }
      const double light = 0.35 + 0.65 * std::max(0.0, normal.dot(sun));
      const double value = 255.0 * albedo * light * (0.6 + 0.8 * grain);
      auto& px = image.at<cv::Vec3b>(row, col);
      for (int ch = 0; ch < 3; ++ch) {
        px[ch] = static_cast<unsigned char>(std::clamp(value * tint[ch] + sensor(image_rng_), 0.0, 255.0));
      }
    }
  }
  return image;
}

}  // namespace rover
