#include "rover_server/manipulation/manipulation_options.h"

#include <cmath>
#include <string>

#include "common/geometry/pose2.h"

namespace rover {
namespace {

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

Status Require(bool ok, const std::string& what) { return ok ? Status::Ok() : Status::Error("manipulation." + what); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Defaults.
//  Joints: appendix A's branches (theta1 in [0, 180], theta2 in [-90, 90], theta3 in [0, 180])
//    inside the arm's stops (theta3 175, theta4 +-170, jaw -10..100 deg), kept 1 deg clear of
//    every stop: homing leaves each joint's angle uncertain by up to about a degree. Home and stow:
//    the folded pose (90, -80, 170, 0, 0) over the bench, where the IR windows are.
//  Homing: 0.05 deg steps put the edge-to-edge centre within a step of the window's centre, well
//    inside the thesis's ~1 deg; a +-15 deg search covers the encoders' +-10 deg power-up error.
//  Hand-eye: the design mount (frame 0 at (0.30, -0.1478, 0.25), x0 to the rover's right) until a
//    calibration replaces it (rover_lab eval arm calibrates before its trials).
//  Strain: the gauges' nominal 23 microstrain per N m (a 25 x 1.5 mm carbon tube). Limit 250
//    microstrain, ~11 N m at the shoulder: below the motors' ~13.5 N m stall, so a routine stops
//    on strain before the arm stalls or its links are overloaded.
//  Tilt: up to 30 deg off vertical, which a face pressed on a rock or a close-up tolerate.
//  Cache, tray, body: the rover's drawings (thesis 2.1.1 gives none; these match the simulator).
//    A deposit holds the mouth 6 cm above the cache opening, inside its 15 cm throat.
//  Acquire: jaw 60 deg (a 6 cm sample needs 52), the closed-jaw tip 2.5 cm under the sample's
//    located point so the mouth line runs through the rock, three tries 1.5 cm apart (the
//    grasp's tolerance), lifted to 0.30 m (the cache's height) before it swings over.
//  Image: lens 8 cm above the rock's located point (the close-up camera's 4 cm field); up to
//    three re-centring moves on the rock's blob.
//  Abrade: 5-15 N (a light abrading load; the abrader's 2 N/mm head takes 2.5-7.5 mm of it),
//    1.5 mm steps while feeling for the rock, 10 s in the band, a contact 1.5 cm under the located
//    point is soil beside the rock.
//  Deploy: the last visual fix with the sample 0.5 m ahead, still in the cameras' view, turning
//    until it is within 4 mm of the centre line (the pad senses a 2 cm pebble only if its centre or
//    one of its rim points lands on it); then a blind leg to the pad and touch-downs 1.2 cm apart
//    (under a small sample's width).
//  Trench: 1.5 cm stroke steps; the strain target is 80% of the limit (200 microstrain). The fixed
//    pattern's bite, 2.5 cm, is the deepest constant bite that keeps the hardest simulant under
//    that target at the deepest trench the command takes (6 cm): measured on the simulated arm,
//    197 microstrain (2 cm: 192; 3 cm would pass it). The adaptive pattern starts from that
//    known-safe bite and servoes it per station on the strain, up to 6 cm (the deepest trench) a bite. The surface is
//    found by feel: 3 microstrain is six times the gauges' noise, a few millimetres of soil.
// ---------------------------------------------------------------------------------------------
proto::ManipulationOptions DefaultManipulationOptions() {
  proto::ManipulationOptions o;
  struct J {
    double min, max, home, stow;
  };
  const J joints[5] = {{1.0, 179.0, 90.0, 90.0},
                       {-89.0, 89.0, -80.0, -80.0},
                       {0.0, 174.0, 170.0, 170.0},
                       {-169.0, 169.0, 0.0, 0.0},
                       {-9.0, 99.0, 0.0, 0.0}};
  for (const J& j : joints) {
    auto* joint = o.add_joints();
    joint->set_min_deg(j.min);
    joint->set_max_deg(j.max);
    joint->set_home_deg(j.home);
    joint->set_stow_deg(j.stow);
  }
  auto* h = o.mutable_homing();
  h->set_step_deg(0.05);
  h->set_search_deg(15.0);
  h->set_at_startup(true);
  auto* he = o.mutable_hand_eye();
  auto* t = he->mutable_t_rover_arm0();
  t->set_x_m(0.30);
  t->set_y_m(-0.1478);
  t->set_z_m(0.25);
  t->set_roll_deg(0.0);
  t->set_pitch_deg(0.0);
  t->set_yaw_deg(-90.0);
  he->set_rms_residual_m(0.0);
  he->set_source("design");
  auto* s = o.mutable_strain();
  s->set_link2_microstrain_per_n_m(23.0);
  s->set_link3_microstrain_per_n_m(23.0);
  s->set_limit_microstrain(250.0);
  s->set_min_conditioning(0.05);
  auto* c = o.mutable_cache();
  c->set_x_m(0.20);
  c->set_y_m(0.22);
  c->set_z_m(0.30);
  c->set_radius_m(0.04);
  c->set_volume_m3(5.0e-4);
  c->set_packing_fraction(0.6);
  c->set_deposit_height_m(0.06);
  auto* b = o.mutable_body();
  b->set_front_x_m(0.315);
  b->set_half_width_m(0.23);
  b->set_margin_m(0.03);
  auto* tr = o.mutable_tray();
  tr->set_pivot_x_m(0.25);
  tr->set_pivot_z_m(0.12);
  tr->set_link_m(0.18);
  tr->set_max_deg(90.0);
  tr->set_pad_radius_m(0.025);
  o.set_pointing_tolerance_deg(1.0);
  o.set_linear_step_m(0.01);
  o.set_max_tilt_deg(30.0);
  auto* a = o.mutable_acquire();
  a->set_jaw_open_deg(60.0);
  a->set_approach_height_m(0.10);
  a->set_mouth_below_m(0.025);
  a->set_carry_height_m(0.30);
  a->set_attempts(3);
  a->set_retry_step_m(0.015);
  a->set_grasp_min_jaw_deg(5.0);
  a->set_nominal_sample_diameter_m(0.04);
  auto* im = o.mutable_image();
  im->set_standoff_m(0.08);
  im->set_recentre_passes(3);
  im->set_field_m(0.04);
  auto* ab = o.mutable_abrade();
  ab->set_force_min_n(5.0);
  ab->set_force_max_n(15.0);
  ab->set_approach_height_m(0.05);
  ab->set_step_m(0.0015);
  ab->set_max_below_m(0.03);
  ab->set_hold_s(10.0);
  ab->set_spring_n_per_m(2000.0);
  ab->set_ground_below_m(0.015);
  ab->set_attempts(3);
  auto* d = o.mutable_deploy();
  d->set_fix_at_x_m(0.50);
  d->set_max_range_m(2.0);
  d->set_align_tolerance_m(0.004);
  d->set_search_step_m(0.012);
  d->set_search_steps(4);
  d->set_contact_height_fraction(0.5);
  d->set_min_contact_height_m(0.008);
  d->set_nominal_slip(0.2);
  auto* tc = o.mutable_trench();
  tc->set_stroke_step_m(0.015);
  tc->set_first_bite_m(0.025);
  tc->set_min_bite_m(0.005);
  tc->set_max_bite_m(0.06);
  tc->set_strain_target_fraction(0.8);
  tc->set_fixed_bite_m(0.025);
  tc->set_approach_height_m(0.03);
  tc->set_max_passes(12);
  tc->set_depth_tolerance_m(0.003);
  tc->set_max_length_m(0.25);
  tc->set_max_depth_m(0.06);
  tc->set_adaptive(true);
  tc->set_scoop_width_m(0.04);
  tc->set_touch_microstrain(3.0);
  return o;
}

proto::ManipulationOptions ResolveManipulationOptions(const proto::ManipulationOptions& overrides) {
  proto::ManipulationOptions o = DefaultManipulationOptions();
  if (overrides.joints_size() > 0) o.clear_joints();
  o.MergeFrom(overrides);
  return o;
}

Status ValidateManipulationOptions(const proto::ManipulationOptions& o) {
  if (o.joints_size() != 5) return Status::Error("manipulation.joints must list exactly 5 joints");
  for (int i = 0; i < 5; ++i) {
    const auto& j = o.joints(i);
    const std::string name = "joints[" + std::to_string(i) + "]";
    if (auto s = Require(InRange(j.min_deg(), -360, 360) && InRange(j.max_deg(), j.min_deg() + 1e-6, 360),
                         name + ": need -360 <= min_deg < max_deg <= 360");
        !s.ok()) {
      return s;
    }
    if (auto s = Require(InRange(j.stow_deg(), j.min_deg(), j.max_deg()), name + ".stow_deg must lie inside the joint's range");
        !s.ok()) {
      return s;
    }
    if (auto s = Require(InRange(j.home_deg(), -360, 360), name + ".home_deg must be finite"); !s.ok()) return s;
  }
  const auto& h = o.homing();
  if (auto s = Require(InRange(h.step_deg(), 1e-3, 1.0), "homing.step_deg must be in [0.001, 1]"); !s.ok()) return s;
  if (auto s = Require(InRange(h.search_deg(), h.step_deg(), 90.0), "homing.search_deg must be in [step_deg, 90]"); !s.ok()) {
    return s;
  }
  const auto& t = o.hand_eye().t_rover_arm0();
  for (double v : {t.x_m(), t.y_m(), t.z_m()}) {
    if (!InRange(v, -2.0, 2.0)) return Status::Error("manipulation.hand_eye.T_rover_arm0 translation must be within 2 m");
  }
  for (double v : {t.roll_deg(), t.pitch_deg(), t.yaw_deg()}) {
    if (!InRange(v, -360.0, 360.0)) return Status::Error("manipulation.hand_eye.T_rover_arm0 angles must be in [-360, 360]");
  }
  const auto& s = o.strain();
  if (!InRange(s.link2_microstrain_per_n_m(), 1e-6, 1e4) || !InRange(s.link3_microstrain_per_n_m(), 1e-6, 1e4)) {
    return Status::Error("manipulation.strain.link*_microstrain_per_n_m must be in (0, 1e4]");
  }
  if (auto r = Require(InRange(s.limit_microstrain(), 1.0, 1e5), "strain.limit_microstrain must be in [1, 1e5]"); !r.ok()) {
    return r;
  }
  if (auto r = Require(InRange(s.min_conditioning(), 0.0, 1.0), "strain.min_conditioning must be in [0, 1]"); !r.ok()) return r;
  const auto& c = o.cache();
  for (double v : {c.x_m(), c.y_m(), c.z_m()}) {
    if (!InRange(v, -2.0, 2.0)) return Status::Error("manipulation.cache position must be within 2 m");
  }
  if (!InRange(c.radius_m(), 1e-3, 0.5) || !InRange(c.volume_m3(), 1e-7, 0.1) || !InRange(c.packing_fraction(), 0.05, 1.0) ||
      !InRange(c.deposit_height_m(), 0.0, 0.5)) {
    return Status::Error(
        "manipulation.cache: need radius_m in (0, 0.5], volume_m3 in (0, 0.1], packing_fraction in [0.05, 1], "
        "deposit_height_m in [0, 0.5]");
  }
  const auto& b = o.body();
  if (!InRange(b.front_x_m(), -2, 2) || !InRange(b.half_width_m(), 0, 2) || !InRange(b.margin_m(), 0, 0.5)) {
    return Status::Error("manipulation.body: front_x_m in [-2, 2], half_width_m in [0, 2], margin_m in [0, 0.5]");
  }
  const auto& tr = o.tray();
  if (!InRange(tr.link_m(), 0.01, 1.0) || !InRange(tr.max_deg(), 1.0, 180.0) || !InRange(tr.pad_radius_m(), 0.0, 0.2) ||
      !InRange(tr.pivot_x_m(), -1, 1) || !InRange(tr.pivot_z_m(), 0, 1)) {
    return Status::Error("manipulation.tray: link_m in [0.01, 1], max_deg in [1, 180], pad_radius_m in [0, 0.2], pivot in range");
  }
  if (auto r = Require(InRange(o.pointing_tolerance_deg(), 1e-6, 45.0), "pointing_tolerance_deg must be in (0, 45]"); !r.ok()) {
    return r;
  }
  if (auto r = Require(InRange(o.linear_step_m(), 1e-3, 0.1), "linear_step_m must be in [0.001, 0.1]"); !r.ok()) return r;
  if (auto r = Require(InRange(o.max_tilt_deg(), 0.0, 80.0), "max_tilt_deg must be in [0, 80]"); !r.ok()) return r;
  const auto& a = o.acquire();
  const double jaw_max = o.joints(4).max_deg();
  if (!InRange(a.jaw_open_deg(), 1.0, jaw_max) || !InRange(a.approach_height_m(), 0.0, 0.5) ||
      !InRange(a.mouth_below_m(), -0.1, 0.1) || !InRange(a.carry_height_m(), 0.0, 1.0) || a.attempts() < 1 ||
      a.attempts() > 10 || !InRange(a.retry_step_m(), 0.0, 0.1) || !InRange(a.grasp_min_jaw_deg(), 0.0, a.jaw_open_deg()) ||
      !InRange(a.nominal_sample_diameter_m(), 1e-3, 0.3)) {
    return Status::Error(
        "manipulation.acquire: jaw_open_deg in [1, joint 5 max], approach_height_m in [0, 0.5], mouth_below_m in "
        "[-0.1, 0.1], carry_height_m in [0, 1], attempts in [1, 10], retry_step_m in [0, 0.1], grasp_min_jaw_deg in "
        "[0, jaw_open_deg], nominal_sample_diameter_m in (0, 0.3]");
  }
  const auto& im = o.image();
  if (!InRange(im.standoff_m(), 0.01, 0.3) || im.recentre_passes() > 5 || !InRange(im.field_m(), 1e-3, 1.0)) {
    return Status::Error("manipulation.image: standoff_m in [0.01, 0.3], recentre_passes <= 5, field_m in (0, 1]");
  }
  const auto& ab = o.abrade();
  if (!InRange(ab.force_min_n(), 0.1, 200) || !InRange(ab.force_max_n(), ab.force_min_n() + 0.1, 200) ||
      !InRange(ab.approach_height_m(), 0.005, 0.3) || !InRange(ab.step_m(), 1e-4, 0.02) ||
      !InRange(ab.max_below_m(), 0.0, 0.2) || !InRange(ab.hold_s(), 0.0, 600) || !InRange(ab.spring_n_per_m(), 1, 1e7) ||
      !InRange(ab.ground_below_m(), 0.0, 0.2) || ab.attempts() < 1 || ab.attempts() > 10) {
    return Status::Error(
        "manipulation.abrade: 0.1 <= force_min_n < force_max_n <= 200, approach_height_m in [0.005, 0.3], step_m in "
        "[1e-4, 0.02], max_below_m in [0, 0.2], hold_s in [0, 600], spring_n_per_m in [1, 1e7], ground_below_m in "
        "[0, 0.2], attempts in [1, 10]");
  }
  // The spring must be able to resolve the band within one step.
  if (ab.spring_n_per_m() * ab.step_m() > ab.force_max_n() - ab.force_min_n()) {
    return Status::Error("manipulation.abrade: one step (step_m x spring_n_per_m) must be smaller than the force band");
  }
  const auto& d = o.deploy();
  if (!InRange(d.fix_at_x_m(), 0.2, 2.0) || !InRange(d.max_range_m(), d.fix_at_x_m(), 10.0) ||
      !InRange(d.align_tolerance_m(), 1e-4, 0.2) || !InRange(d.search_step_m(), 1e-3, 0.1) || d.search_steps() > 20 ||
      !InRange(d.contact_height_fraction(), 0.0, 1.0) || !InRange(d.min_contact_height_m(), 0.0, 0.2) ||
      !InRange(d.nominal_slip(), 0.0, 0.9)) {
    return Status::Error(
        "manipulation.deploy: fix_at_x_m in [0.2, 2], max_range_m in [fix_at_x_m, 10], align_tolerance_m in "
        "(0, 0.2], search_step_m in [0.001, 0.1], search_steps <= 20, contact_height_fraction in [0, 1], "
        "min_contact_height_m in [0, 0.2], nominal_slip in [0, 0.9]");
  }
  const auto& tc = o.trench();
  if (!InRange(tc.stroke_step_m(), 1e-3, 0.1) || !InRange(tc.min_bite_m(), 1e-4, 0.1) ||
      !InRange(tc.max_bite_m(), tc.min_bite_m(), 0.2) || !InRange(tc.first_bite_m(), tc.min_bite_m(), tc.max_bite_m()) ||
      !InRange(tc.fixed_bite_m(), tc.min_bite_m(), tc.max_bite_m()) || !InRange(tc.strain_target_fraction(), 0.05, 1.0) ||
      !InRange(tc.approach_height_m(), 0.0, 0.3) || tc.max_passes() < 1 || tc.max_passes() > 100 ||
      !InRange(tc.depth_tolerance_m(), 0.0, 0.05) || !InRange(tc.max_length_m(), 0.01, 1.0) ||
      !InRange(tc.max_depth_m(), 0.001, 0.3) || !InRange(tc.scoop_width_m(), 0.001, 0.3) ||
      !InRange(tc.touch_microstrain(), 0.1, 1000.0)) {
    return Status::Error(
        "manipulation.trench: stroke_step_m in [0.001, 0.1], min_bite_m <= first_bite_m, fixed_bite_m <= max_bite_m, "
        "strain_target_fraction in [0.05, 1], approach_height_m in [0, 0.3], max_passes in [1, 100], "
        "depth_tolerance_m in [0, 0.05], max_length_m in [0.01, 1], max_depth_m in [0.001, 0.3], scoop_width_m in "
        "[0.001, 0.3], touch_microstrain in [0.1, 1000]");
  }
  return Status::Ok();
}

MicroArmIkLimits IkLimitsFrom(const proto::ManipulationOptions& o) {
  MicroArmIkLimits limits;
  for (int i = 0; i < 5; ++i) limits.joints[i] = {DegToRad(o.joints(i).min_deg()), DegToRad(o.joints(i).max_deg())};
  return limits;
}

Eigen::Isometry3d ToIsometry(const proto::RigidTransformOptions& t) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = (Eigen::AngleAxisd(DegToRad(t.yaw_deg()), Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(DegToRad(t.pitch_deg()), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(DegToRad(t.roll_deg()), Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
  out.translation() = Eigen::Vector3d(t.x_m(), t.y_m(), t.z_m());
  return out;
}

proto::RigidTransformOptions FromIsometry(const Eigen::Isometry3d& t) {
  proto::RigidTransformOptions out;
  out.set_x_m(t.translation().x());
  out.set_y_m(t.translation().y());
  out.set_z_m(t.translation().z());
  // Z-Y-X Euler angles of R = Rz(yaw) Ry(pitch) Rx(roll).
  const Eigen::Matrix3d& r = t.linear();
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  const double roll = std::atan2(r(2, 1), r(2, 2));
  out.set_roll_deg(RadToDeg(roll));
  out.set_pitch_deg(RadToDeg(pitch));
  out.set_yaw_deg(RadToDeg(yaw));
  return out;
}

}  // namespace rover
