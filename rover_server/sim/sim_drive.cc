#include "rover_server/sim/sim_drive.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>

namespace rover {
namespace {

// A yaw kick from mounting a rock plays out over about a second rather than in one step.
constexpr double kKickRateRadPerS = 0.05;
// Bisection steps that bring a blocked step up to the contact (4 mm / 2^6 < 0.1 mm).
constexpr int kContactBisections = 6;

bool Finite(double v) { return std::isfinite(v); }
bool InRange(double v, double lo, double hi) { return Finite(v) && v >= lo && v <= hi; }

// A body-frame rectangle: centre and half extents along the body's x and y.
struct Rect {
  double cx, cy, hx, hy;
};

using Quad = std::array<Eigen::Vector2d, 4>;

Quad Corners(const Pose2& pose, const Rect& r) {
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  Quad q;
  const double sx[4] = {1, 1, -1, -1}, sy[4] = {1, -1, -1, 1};
  for (int i = 0; i < 4; ++i) {
    const double bx = r.cx + sx[i] * r.hx, by = r.cy + sy[i] * r.hy;
    q[i] = {pose.x_m + c * bx - s * by, pose.y_m + s * bx + c * by};
  }
  return q;
}

// Does the convex quad touch the part of the rock that stands more than `above_ground_m` above
// the ground at the rock's centre? That part is the rock's plan ellipse shrunk to the height:
// an ellipsoid's section at z0 > centre has semi-axes scaled by sqrt(1 - ((z0 - cz) / rz)^2);
// below the centre the whole outline counts, the overhang treated as a wall.
bool QuadTouchesRock(const Quad& quad, const RockModel& rock, double ground_z_m,
                     double above_ground_m) {
  const double z0 = ground_z_m + above_ground_m;
  const double w = (z0 - rock.center_m.z()) / rock.radii_m.z();
  if (w >= 1.0) return false;
  const double scale = w > 0.0 ? std::sqrt(1.0 - w * w) : 1.0;
  const double a = rock.radii_m.x() * scale, b = rock.radii_m.y() * scale;
  const double c = std::cos(rock.yaw_rad), s = std::sin(rock.yaw_rad);
  // In the ellipse's normalised frame the ellipse is the unit circle and the quad a parallelogram.
  std::array<Eigen::Vector2d, 4> p;
  for (int i = 0; i < 4; ++i) {
    const double dx = quad[i].x() - rock.center_m.x(), dy = quad[i].y() - rock.center_m.y();
    p[i] = {(c * dx + s * dy) / a, (-s * dx + c * dy) / b};
  }
  bool all_pos = true, all_neg = true;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d& p0 = p[i];
    const Eigen::Vector2d& p1 = p[(i + 1) % 4];
    const Eigen::Vector2d e = p1 - p0;
    const double cross = e.x() * (-p0.y()) - e.y() * (-p0.x());
    all_pos &= cross >= 0.0;
    all_neg &= cross <= 0.0;
    // Distance from the origin to the edge.
    const double len2 = e.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp(-p0.dot(e) / len2, 0.0, 1.0) : 0.0;
    if ((p0 + t * e).squaredNorm() <= 1.0) return true;
  }
  return all_pos || all_neg;  // the circle's centre lies inside the quad
}

bool Contains(const std::vector<std::uint32_t>& ids, std::uint32_t id) {
  return std::find(ids.begin(), ids.end(), id) != ids.end();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Defaults and the statistics they give.
//
// Geometry: LSR as thesis 2.1.1 describes it and the brief sizes it. The climb limit is half a
// wheel diameter (= one wheel radius, 0.065 m), the height the thesis's planner (5.5.3) and our
// obstacle avoidance ("ignore_below_m: half a wheel") treat as the start of an obstacle. The
// body's 0.12 m clearance lets the rover straddle rocks up to that height between its wheels.
//
// Slip and drift: skid steering on the yard's simulant. The one number the thesis gives for a
// single motion is a 10 deg commanded turn measured at 8.26 deg (3.3.1), 17% under-rotation, on
// the yard's typical soil; turn slip 0.05 + 0.30 s gives 0.155 at the roaming yard's base
// softness 0.35. Forward slip 0.04 + 0.40 s gives 0.18 there and up to 0.44 in the softest
// patches; heading drift 5 deg per metre (1 sigma per move) plus +-0.02 side-to-side slip is
// about 1.2 deg per 20 cm increment. Rocks: a wheel on a rock at the climb limit loses half its
// side's speed, mounting it kicks the heading by 2 deg (1 sigma, scaled by height), and 15% of
// wheel-rock meetings snag (thesis 5.5.1): no progress for 30-100% of the rest of the move and a
// slew of up to 10 deg towards the rock. The free parameters (drift, rock effects, the slip
// spread) were tuned so dead reckoning matches table 4.1's reactive run: 48 forwards of 20 cm,
// 31 turns of 10 deg, "approximately 6 m", dead reckoning off by 1.34 m on average, 2.83 m max.
//
// Measured, `build/bin/sim_drive_eval --runs 50` (roaming_yard, seeds 1-50, the roaming policy of
// roaming_eval.h: 48 forwards, 36.8 turns per run on average, no collisions):
//   dead-reckoning error   mean over run 1.18 m   max over run 2.19 m   (averaged over runs)
//                          worst run's max 5.62 m, final 1.16 m
//   true path 7.50 m for 9.6 m commanded (22% lost to slip); 1.8 rock climbs, 0.20 snags a run
//   with 500 runs: mean 1.24 m, max 2.29 m, worst 5.99 m.
// Without rock effects the mean is 1.01 m (max 1.80); without heading drift 1.02 m (max 1.81);
// without forward slip 0.87 m (max 2.30). Zeroing every slip and rock term leaves dead reckoning
// exact (pinned by RoamingEvalTest).
// ---------------------------------------------------------------------------------------------
proto::SimDriveOptions DefaultSimDriveOptions() {
  proto::SimDriveOptions o;
  o.set_forward_speed_m_per_s(0.04);
  o.set_turn_rate_deg_per_s(2.0);
  o.set_step_s(0.1);
  o.set_seed(1);
  auto* g = o.mutable_geometry();
  g->set_wheel_radius_m(0.065);
  g->set_wheel_width_m(0.06);
  g->set_track_m(0.40);
  g->set_wheelbase_m(0.50);
  g->set_body_length_m(0.60);
  g->set_body_width_m(0.45);
  g->set_ground_clearance_m(0.12);
  g->set_max_climb_height_m(0.065);
  g->set_min_rock_effect_height_m(0.01);
  auto* s = o.mutable_slip();
  s->set_forward_slip_at_softness_0(0.04);
  s->set_forward_slip_at_softness_1(0.44);
  s->set_forward_slip_stddev(0.05);
  s->set_side_slip_stddev(0.02);
  s->set_heading_drift_stddev_deg_per_m(5.0);
  s->set_turn_slip_at_softness_0(0.05);
  s->set_turn_slip_at_softness_1(0.35);
  s->set_turn_slip_stddev(0.06);
  s->set_turn_creep_stddev_m_per_s(0.001);
  auto* r = o.mutable_rocks();
  r->set_climb_slowdown(0.5);
  r->set_climb_yaw_kick_stddev_deg(2.0);
  r->set_snag_probability(0.15);
  r->set_snag_yaw_max_deg(10.0);
  r->set_snag_hold_fraction_min(0.3);
  r->set_snag_hold_fraction_max(1.0);
  return o;
}

Status ValidateSimDriveOptions(const proto::SimDriveOptions& o) {
  if (!InRange(o.forward_speed_m_per_s(), 1e-4, 1.0)) {
    return Status::Error("sim_drive.forward_speed_m_per_s must be in (0, 1] (thesis: 0.04)");
  }
  if (!InRange(o.turn_rate_deg_per_s(), 1e-3, 90.0)) {
    return Status::Error("sim_drive.turn_rate_deg_per_s must be in (0, 90] (thesis: 2)");
  }
  if (!InRange(o.step_s(), 1e-4, 0.1)) {
    return Status::Error("sim_drive.step_s must be in (0, 0.1] simulated seconds");
  }
  const auto& g = o.geometry();
  for (double v : {g.wheel_radius_m(), g.wheel_width_m(), g.track_m(), g.wheelbase_m(),
                   g.body_length_m(), g.body_width_m(), g.ground_clearance_m(),
                   g.max_climb_height_m()}) {
    if (!InRange(v, 1e-3, 5.0)) {
      return Status::Error("sim_drive.geometry: every length must be in (0, 5] m");
    }
  }
  if (g.track_m() <= g.wheel_width_m()) {
    return Status::Error("sim_drive.geometry.track_m must exceed wheel_width_m");
  }
  if (g.max_climb_height_m() > 2.0 * g.wheel_radius_m()) {
    return Status::Error("sim_drive.geometry.max_climb_height_m must be <= a wheel diameter");
  }
  if (g.max_climb_height_m() > g.ground_clearance_m()) {
    return Status::Error(
        "sim_drive.geometry.max_climb_height_m must be <= ground_clearance_m (a rock the wheels "
        "climb must pass under the body)");
  }
  if (!InRange(g.min_rock_effect_height_m(), 0.0, g.max_climb_height_m())) {
    return Status::Error("sim_drive.geometry.min_rock_effect_height_m must be in [0, max_climb_height_m]");
  }
  const auto& s = o.slip();
  for (double v : {s.forward_slip_at_softness_0(), s.forward_slip_at_softness_1(),
                   s.turn_slip_at_softness_0(), s.turn_slip_at_softness_1()}) {
    if (!InRange(v, 0.0, 0.95)) {
      return Status::Error("sim_drive.slip: mean slips must be in [0, 0.95]");
    }
  }
  for (double v : {s.forward_slip_stddev(), s.side_slip_stddev(), s.turn_slip_stddev()}) {
    if (!InRange(v, 0.0, 0.5)) return Status::Error("sim_drive.slip: slip stddevs must be in [0, 0.5]");
  }
  if (!InRange(s.heading_drift_stddev_deg_per_m(), 0.0, 90.0)) {
    return Status::Error("sim_drive.slip.heading_drift_stddev_deg_per_m must be in [0, 90]");
  }
  if (!InRange(s.turn_creep_stddev_m_per_s(), 0.0, 0.1)) {
    return Status::Error("sim_drive.slip.turn_creep_stddev_m_per_s must be in [0, 0.1]");
  }
  const auto& r = o.rocks();
  if (!InRange(r.climb_slowdown(), 0.0, 0.95)) {
    return Status::Error("sim_drive.rocks.climb_slowdown must be in [0, 0.95]");
  }
  if (!InRange(r.climb_yaw_kick_stddev_deg(), 0.0, 45.0)) {
    return Status::Error("sim_drive.rocks.climb_yaw_kick_stddev_deg must be in [0, 45]");
  }
  if (!InRange(r.snag_probability(), 0.0, 1.0)) {
    return Status::Error("sim_drive.rocks.snag_probability must be in [0, 1]");
  }
  if (!InRange(r.snag_yaw_max_deg(), 0.0, 90.0)) {
    return Status::Error("sim_drive.rocks.snag_yaw_max_deg must be in [0, 90]");
  }
  if (!InRange(r.snag_hold_fraction_min(), 0.0, 1.0) ||
      !InRange(r.snag_hold_fraction_max(), r.snag_hold_fraction_min(), 1.0)) {
    return Status::Error(
        "sim_drive.rocks: need 0 <= snag_hold_fraction_min <= snag_hold_fraction_max <= 1");
  }
  return Status::Ok();
}

SimDrive::SimDrive(const SimWorld* world, SimClock* clock, const proto::SimDriveOptions& options,
                   const Pose2& start)
    : world_(world), clock_(clock), options_(options), pose_(start), rng_(options.seed()) {
  const auto& g = options_.geometry();
  const double half_base = 0.5 * g.wheelbase_m(), half_track = 0.5 * g.track_m();
  for (int side = 0; side < 2; ++side) {
    const double y = side == 0 ? half_track : -half_track;
    wheel_xy_m_[side * 3 + 0] = {half_base, y};
    wheel_xy_m_[side * 3 + 1] = {0.0, y};
    wheel_xy_m_[side * 3 + 2] = {-half_base, y};
  }
  contacts_ = Probe(pose_);
}

SimDrive::SimDrive(const SimWorld* world, SimClock* clock, const proto::SimDriveOptions& options)
    : SimDrive(world, clock, options, world->start_pose()) {}

double SimDrive::NominalSpeedMPerS() const { return options_.forward_speed_m_per_s(); }
double SimDrive::NominalTurnRateRadPerS() const { return DegToRad(options_.turn_rate_deg_per_s()); }

DriveResult SimDrive::Forward(double duration_s) { return Move(duration_s, +1, 0); }
DriveResult SimDrive::Backward(double duration_s) { return Move(duration_s, -1, 0); }
DriveResult SimDrive::TurnInPlace(double duration_s, TurnDirection direction) {
  return Move(duration_s, 0, direction == TurnDirection::kLeft ? +1 : -1);
}

void SimDrive::Stop() { stop_generation_.fetch_add(1); }

std::optional<Pose2> SimDrive::TruePose() const {
  std::lock_guard<std::mutex> lock(pose_mutex_);
  return pose_;
}

void SimDrive::SetTruePose(const Pose2& pose) {
  std::lock_guard<std::mutex> move_lock(move_mutex_);
  {
    std::lock_guard<std::mutex> lock(pose_mutex_);
    pose_ = pose;
  }
  contacts_ = Probe(pose);
  kick_remaining_rad_ = 0.0;
  snag_remaining_s_ = 0.0;
}

SimDriveStats SimDrive::stats() const {
  std::lock_guard<std::mutex> lock(pose_mutex_);
  return stats_;
}

bool SimDrive::WouldCollideAt(const Pose2& pose) const { return !Probe(pose).blocking.empty(); }

bool SimDrive::ObstacleAhead(const Pose2& pose, double lookahead_m, double side_margin_m) const {
  const auto& g = options_.geometry();
  const double ahead = std::max(0.0, lookahead_m);
  const double half_width =
      0.5 * std::max(g.body_width_m(), g.track_m() + g.wheel_width_m()) + std::max(0.0, side_margin_m);
  const double front = 0.5 * g.body_length_m() + ahead;
  const Quad corridor = Corners(pose, {0.5 * front, 0.0, 0.5 * front, half_width});
  for (const auto& p : corridor) {
    if (!world_->InsideYard(p.x(), p.y())) return true;
  }
  for (const RockModel* rock : world_->RocksNear(pose.x_m, pose.y_m, std::hypot(front, half_width))) {
    const double ground = world_->GroundHeight(rock->center_m.x(), rock->center_m.y());
    if (rock->top_z_m() - ground <= g.max_climb_height_m()) continue;
    if (QuadTouchesRock(corridor, *rock, ground, g.min_rock_effect_height_m())) return true;
  }
  return false;
}

SimDrive::Contacts SimDrive::Probe(const Pose2& pose) const {
  const auto& g = options_.geometry();
  Contacts out;
  const Rect body{0.0, 0.0, 0.5 * g.body_length_m(), 0.5 * g.body_width_m()};
  std::array<Quad, kWheels> wheels;
  for (int i = 0; i < kWheels; ++i) {
    wheels[i] = Corners(pose, {wheel_xy_m_[i].x(), wheel_xy_m_[i].y(), g.wheel_radius_m(),
                               0.5 * g.wheel_width_m()});
  }
  const Quad body_quad = Corners(pose, body);

  // The yard's edge is a wall.
  bool outside = false;
  for (const auto& p : body_quad) outside |= !world_->InsideYard(p.x(), p.y());
  for (const auto& w : wheels) {
    for (const auto& p : w) outside |= !world_->InsideYard(p.x(), p.y());
  }
  if (outside) out.blocking.push_back(0);

  const double reach = std::hypot(std::max(body.hx, 0.5 * g.wheelbase_m() + g.wheel_radius_m()),
                                  std::max(body.hy, 0.5 * (g.track_m() + g.wheel_width_m())));
  for (const RockModel* rock : world_->RocksNear(pose.x_m, pose.y_m, reach)) {
    const double ground = world_->GroundHeight(rock->center_m.x(), rock->center_m.y());
    const double height = rock->top_z_m() - ground;
    if (height <= g.min_rock_effect_height_m()) continue;
    const bool climbable = height <= g.max_climb_height_m();
    bool blocks = !climbable && QuadTouchesRock(body_quad, *rock, ground, g.ground_clearance_m());
    for (int i = 0; i < kWheels; ++i) {
      if (!QuadTouchesRock(wheels[i], *rock, ground, g.min_rock_effect_height_m())) continue;
      if (!climbable) {
        blocks = true;
      } else {
        out.climbing[i].push_back(rock->id);
        out.climb_height_m[i] = std::max(out.climb_height_m[i], height);
      }
    }
    if (blocks) out.blocking.push_back(rock->id);
  }
  return out;
}

bool SimDrive::AddsBlocking(const Contacts& from, const Contacts& to) {
  for (std::uint32_t id : to.blocking) {
    if (!Contains(from.blocking, id)) return true;
  }
  return false;
}

double SimDrive::SideSoftness(const Pose2& pose, bool left) const {
  double sum = 0.0;
  const int first = left ? 0 : 3;
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  for (int i = first; i < first + 3; ++i) {
    const Eigen::Vector2d& w = wheel_xy_m_[i];
    sum += world_->Softness(pose.x_m + c * w.x() - s * w.y(), pose.y_m + s * w.x() + c * w.y());
  }
  return sum / 3.0;
}

void SimDrive::MeetRocks(const Contacts& before, const Contacts& after, double remaining_s) {
  const auto& g = options_.geometry();
  const auto& r = options_.rocks();
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (int i = 0; i < kWheels; ++i) {
    for (std::uint32_t id : after.climbing[i]) {
      if (Contains(before.climbing[i], id)) continue;
      const RockModel* rock = world_->FindRock(id);
      if (!rock) continue;
      const double height = rock->top_z_m() - world_->GroundHeight(rock->center_m.x(),
                                                                     rock->center_m.y());
      const double severity = std::clamp(height / g.max_climb_height_m(), 0.0, 1.0);
      // Four draws per meeting whatever happens, so the stream stays aligned.
      const double kick = normal(rng_), snag_u = uniform(rng_), hold_u = uniform(rng_),
                   slew_u = uniform(rng_);
      {
        std::lock_guard<std::mutex> lock(pose_mutex_);
        ++stats_.rock_climbs;
      }
      kick_remaining_rad_ += DegToRad(r.climb_yaw_kick_stddev_deg()) * severity * kick;
      if (snag_remaining_s_ <= 0.0 && snag_u < r.snag_probability() && remaining_s > 0.0) {
        const double hold_fraction = r.snag_hold_fraction_min() +
                                     hold_u * (r.snag_hold_fraction_max() - r.snag_hold_fraction_min());
        snag_remaining_s_ = std::max(hold_fraction * remaining_s, options_.step_s());
        // The lodged wheel holds its side back; the other side drags the body round towards it.
        const double towards = i < 3 ? 1.0 : -1.0;
        snag_rate_rad_per_s_ = towards * slew_u * DegToRad(r.snag_yaw_max_deg()) / snag_remaining_s_;
        std::lock_guard<std::mutex> lock(pose_mutex_);
        ++stats_.snags;
      }
    }
  }
}

DriveResult SimDrive::Move(double duration_s, int forward_sign, int turn_sign) {
  DriveResult result;
  if (!(duration_s > 0.0) || !std::isfinite(duration_s)) return result;
  const unsigned generation = stop_generation_.load();
  std::lock_guard<std::mutex> move_lock(move_mutex_);
  const auto& g = options_.geometry();
  const auto& sl = options_.slip();
  const double v_cmd = forward_sign * options_.forward_speed_m_per_s();
  const double w_cmd = turn_sign * DegToRad(options_.turn_rate_deg_per_s());

  MoveDraws d;
  {
    std::normal_distribution<double> normal(0.0, 1.0);
    d.slip_common = sl.forward_slip_stddev() * normal(rng_);
    d.slip_left = sl.side_slip_stddev() * normal(rng_);
    d.slip_right = sl.side_slip_stddev() * normal(rng_);
    d.drift_rad_per_m = DegToRad(sl.heading_drift_stddev_deg_per_m()) * normal(rng_);
    d.turn_slip = sl.turn_slip_stddev() * normal(rng_);
    d.creep_x = sl.turn_creep_stddev_m_per_s() * normal(rng_);
    d.creep_y = sl.turn_creep_stddev_m_per_s() * normal(rng_);
  }
  snag_remaining_s_ = 0.0;  // a lodged rock works loose between motions
  // Injected faults: a locked wheel holds its side still and the motor controller cuts the motion
  // once it sees the stall (the report then says how long the motors ran); loose soil spins the
  // wheels, which the odometry cannot see.
  const bool stuck = faults_ && faults_->Active(proto::FAULT_STUCK_WHEEL);
  const bool stuck_left = faults_ && faults_->options().stuck_wheel() < 3;
  const double stall_s = faults_ ? faults_->options().stuck_stall_s() : 0.0;
  const double fault_slip =
      faults_ && faults_->Active(proto::FAULT_SOFT_SOIL) ? faults_->options().soft_soil_slip() : 0.0;

  Pose2 pose;
  {
    std::lock_guard<std::mutex> lock(pose_mutex_);
    pose = pose_;
    ++stats_.moves;
  }
  const double pace = clock_->real_time_factor();
  double elapsed = 0.0;
  while (elapsed < duration_s) {
    if (stop_generation_.load() != generation) {
      result.stopped = true;
      break;
    }
    if (stuck && elapsed >= stall_s) break;
    const double dt = std::min({options_.step_s(), duration_s - elapsed, stuck ? stall_s - elapsed : duration_s});

    // Body-frame velocity of this step.
    double v = 0.0, vy = 0.0, w = 0.0;
    if (forward_sign != 0) {
      auto side_speed = [&](bool left) {
        const double softness = SideSoftness(pose, left);
        double slip =
            std::clamp(sl.forward_slip_at_softness_0() +
                           (sl.forward_slip_at_softness_1() - sl.forward_slip_at_softness_0()) * softness +
                           d.slip_common + (left ? d.slip_left : d.slip_right),
                       0.0, 0.95);
        if (stuck && left == stuck_left) return 0.0;
        slip = std::max(slip, fault_slip);
        double climb = 0.0;
        for (int i = left ? 0 : 3, end = i + 3; i < end; ++i) {
          climb = std::max(climb, contacts_.climb_height_m[i] / g.max_climb_height_m());
        }
        return v_cmd * (1.0 - slip) * (1.0 - options_.rocks().climb_slowdown() * std::min(climb, 1.0));
      };
      const double v_left = side_speed(true), v_right = side_speed(false);
      v = 0.5 * (v_left + v_right);
      w = (v_right - v_left) / g.track_m() + d.drift_rad_per_m * std::abs(v);
    } else {
      const double softness = 0.5 * (SideSoftness(pose, true) + SideSoftness(pose, false));
      const double turn_slip =
          std::clamp(sl.turn_slip_at_softness_0() +
                         (sl.turn_slip_at_softness_1() - sl.turn_slip_at_softness_0()) * softness +
                         d.turn_slip,
                     -0.2, 0.95);
      // With one side held, only the other turns the body: half the rate, about the held side.
      w = w_cmd * (1.0 - std::max(turn_slip, fault_slip)) * (stuck ? 0.5 : 1.0);
      v = d.creep_x;
      vy = d.creep_y;
    }
    if (snag_remaining_s_ > 0.0) {  // the wheel is held: no progress, only the slew
      v = 0.0;
      vy = 0.0;
      w = snag_rate_rad_per_s_;
      snag_remaining_s_ -= dt;
    }
    if (kick_remaining_rad_ != 0.0) {
      const double kick = std::clamp(kick_remaining_rad_, -kKickRateRadPerS * dt, kKickRateRadPerS * dt);
      w += kick / dt;
      kick_remaining_rad_ -= kick;
    }

    // Exact enough for 0.1 s steps: move along the chord at the mid-step heading.
    auto advance = [&](double fraction) {
      const double h = dt * fraction;
      const double half = 0.5 * w * h;
      return pose.Compose({(v * std::cos(half) - vy * std::sin(half)) * h,
                           (v * std::sin(half) + vy * std::cos(half)) * h, w * h});
    };
    Pose2 next = advance(1.0);
    Contacts next_contacts = Probe(next);
    double fraction = 1.0;
    bool blocked = AddsBlocking(contacts_, next_contacts);
    if (blocked) {
      // Close in on the contact: the largest part of the step that stays clear.
      double lo = 0.0, hi = 1.0;
      for (int k = 0; k < kContactBisections; ++k) {
        const double mid = 0.5 * (lo + hi);
        if (AddsBlocking(contacts_, Probe(advance(mid)))) {
          hi = mid;
        } else {
          lo = mid;
        }
      }
      fraction = lo;
      next = advance(fraction);
      next_contacts = Probe(next);
    }
    const double step_time = dt * fraction;
    if (pace > 0.0 && step_time > 0.0) {
      std::this_thread::sleep_for(std::chrono::duration<double>(step_time / pace));
    }
    MeetRocks(contacts_, next_contacts, duration_s - elapsed - step_time);
    contacts_ = std::move(next_contacts);
    {
      std::lock_guard<std::mutex> lock(pose_mutex_);
      pose_ = next;
      if (blocked) ++stats_.collisions;
    }
    pose = next;
    clock_->Advance(step_time);
    elapsed += step_time;
    if (blocked) {
      result.collided = true;
      break;
    }
  }
  result.duration_s = elapsed;
  result.distance_m = v_cmd * elapsed;
  result.rotation_rad = w_cmd * elapsed;
  return result;
}

}  // namespace rover
