#include "rover_server/sim/sim_arm_options.h"

#include <cmath>
#include <string>

#include "rover_server/hardware/arm.h"

namespace rover {
namespace {

bool Finite(double v) { return std::isfinite(v); }
bool InRange(double v, double lo, double hi) { return Finite(v) && v >= lo && v <= hi; }

}  // namespace

// Every value is explained where operators read it, in deploy/config/sim_arm.textproto.
proto::SimArmOptions DefaultSimArmOptions() {
  proto::SimArmOptions o;
  struct J {
    double speed, min, max, home;
  };
  const J joints[kArmJoints] = {{4.0, 0.0, 180.0, 90.0},
                                {4.0, -90.0, 90.0, -80.0},
                                {4.0, -10.0, 175.0, 170.0},
                                {4.0, -170.0, 170.0, 0.0},
                                {10.0, -10.0, 100.0, 0.0}};
  for (const J& j : joints) {
    auto* joint = o.add_joints();
    joint->set_max_speed_deg_per_s(j.speed);
    joint->set_min_deg(j.min);
    joint->set_max_deg(j.max);
    joint->set_home_deg(j.home);
    joint->set_home_window_deg(2.0);
  }
  o.set_seed(1);
  o.set_step_s(0.05);
  o.set_encoder_offset_max_deg(10.0);
  o.set_home_window_bias_max_deg(0.5);
  o.set_mount_x_m(0.30);
  o.set_mount_y_m(-0.1478);
  o.set_mount_z_m(0.25);
  o.set_mount_yaw_deg(-90.0);
  o.set_link2_microstrain_per_n_m(23.0);
  o.set_link3_microstrain_per_n_m(23.0);
  o.set_strain_noise_microstrain(0.5);
  o.set_strain_limit_microstrain(1000.0);
  o.set_max_joint_torque_n_m(13.5);
  o.set_soil_resistance_base_n_per_m(100.0);
  o.set_soil_resistance_hardness_n_per_m(600.0);
  o.set_scoop_width_m(0.04);
  o.set_excavation_cell_m(0.005);
  o.set_gripper_open_deg(60.0);
  o.set_gripper_closed_deg(0.0);
  o.set_grasp_tolerance_m(0.015);
  o.set_max_sample_diameter_m(0.07);
  o.set_cache_x_m(0.20);
  o.set_cache_y_m(0.22);
  o.set_cache_z_m(0.30);
  o.set_cache_radius_m(0.04);
  o.set_cache_volume_m3(5.0e-4);
  o.set_cache_packing_fraction(0.6);
  o.set_micro_image_size_px(128);
  o.set_micro_image_field_m(0.04);
  o.set_micro_camera_max_range_m(0.30);
  o.set_tray_pivot_x_m(0.25);
  o.set_tray_pivot_z_m(0.12);
  o.set_tray_link_m(0.18);
  o.set_tray_max_deg(90.0);
  o.set_tray_speed_deg_per_s(10.0);
  o.set_tray_pad_radius_m(0.025);
  o.set_abrader_spring_n_per_m(2000.0);
  o.set_abrader_spring_travel_m(0.010);
  o.set_soil_burial_fraction(0.3);
  return o;
}

proto::SimArmOptions ResolveSimArmOptions(const proto::SimArmOptions& overrides) {
  proto::SimArmOptions o = DefaultSimArmOptions();
  if (overrides.joints_size() > 0) o.clear_joints();
  o.MergeFrom(overrides);
  return o;
}

Status ValidateSimArmOptions(const proto::SimArmOptions& o) {
  if (o.joints_size() != kArmJoints) return Status::Error("sim_arm.joints must list exactly 5 joints");
  for (int i = 0; i < kArmJoints; ++i) {
    const auto& j = o.joints(i);
    const std::string name = "sim_arm.joints[" + std::to_string(i) + "]";
    if (!InRange(j.max_speed_deg_per_s(), 1e-3, 180.0)) {
      return Status::Error(name + ".max_speed_deg_per_s must be in (0, 180]");
    }
    if (!InRange(j.min_deg(), -360.0, 360.0) || !InRange(j.max_deg(), j.min_deg() + 1e-6, 360.0)) {
      return Status::Error(name + ": need -360 <= min_deg < max_deg <= 360");
    }
    if (!InRange(j.home_window_deg(), 1e-3, 20.0)) {
      return Status::Error(name + ".home_window_deg must be in (0, 20]");
    }
    const double margin = 0.5 * j.home_window_deg() + o.home_window_bias_max_deg();
    if (!InRange(j.home_deg(), j.min_deg() + margin, j.max_deg() - margin)) {
      return Status::Error(name + ".home_deg must lie inside the limits with its whole window");
    }
  }
  if (!InRange(o.step_s(), 1e-4, 0.1)) return Status::Error("sim_arm.step_s must be in (0, 0.1]");
  if (!InRange(o.encoder_offset_max_deg(), 0.0, 90.0)) {
    return Status::Error("sim_arm.encoder_offset_max_deg must be in [0, 90]");
  }
  if (!InRange(o.home_window_bias_max_deg(), 0.0, 5.0)) {
    return Status::Error("sim_arm.home_window_bias_max_deg must be in [0, 5]");
  }
  for (double v : {o.mount_x_m(), o.mount_y_m(), o.mount_z_m()}) {
    if (!InRange(v, -2.0, 2.0)) return Status::Error("sim_arm.mount_*_m must be in [-2, 2]");
  }
  if (!InRange(o.mount_yaw_deg(), -360.0, 360.0)) {
    return Status::Error("sim_arm.mount_yaw_deg must be in [-360, 360]");
  }
  if (!InRange(o.link2_microstrain_per_n_m(), 1e-6, 1e4) || !InRange(o.link3_microstrain_per_n_m(), 1e-6, 1e4)) {
    return Status::Error("sim_arm.link*_microstrain_per_n_m must be in (0, 1e4]");
  }
  if (!InRange(o.strain_noise_microstrain(), 0.0, 1e3)) {
    return Status::Error("sim_arm.strain_noise_microstrain must be in [0, 1000]");
  }
  if (!InRange(o.strain_limit_microstrain(), 1.0, 1e5)) {
    return Status::Error("sim_arm.strain_limit_microstrain must be in [1, 1e5]");
  }
  if (!InRange(o.max_joint_torque_n_m(), 1e-3, 1e3)) {
    return Status::Error("sim_arm.max_joint_torque_n_m must be in (0, 1000]");
  }
  if (!InRange(o.soil_resistance_base_n_per_m(), 0.0, 1e5) ||
      !InRange(o.soil_resistance_hardness_n_per_m(), 0.0, 1e5)) {
    return Status::Error("sim_arm.soil_resistance_*_n_per_m must be in [0, 1e5]");
  }
  if (!InRange(o.scoop_width_m(), 1e-3, 0.2)) return Status::Error("sim_arm.scoop_width_m must be in (0, 0.2]");
  if (!InRange(o.excavation_cell_m(), 1e-3, o.scoop_width_m())) {
    return Status::Error("sim_arm.excavation_cell_m must be in [0.001, scoop_width_m]");
  }
  const auto& jaw = o.joints(4);
  if (!InRange(o.gripper_closed_deg(), jaw.min_deg(), jaw.max_deg()) ||
      !InRange(o.gripper_open_deg(), o.gripper_closed_deg() + 1e-6, jaw.max_deg())) {
    return Status::Error("sim_arm: need joint-5 min <= gripper_closed_deg < gripper_open_deg <= max");
  }
  if (!InRange(o.grasp_tolerance_m(), 0.0, 0.1)) return Status::Error("sim_arm.grasp_tolerance_m must be in [0, 0.1]");
  if (!InRange(o.max_sample_diameter_m(), 1e-3, 0.3)) {
    return Status::Error("sim_arm.max_sample_diameter_m must be in (0, 0.3]");
  }
  for (double v : {o.cache_x_m(), o.cache_y_m(), o.cache_z_m()}) {
    if (!InRange(v, -2.0, 2.0)) return Status::Error("sim_arm.cache_*_m must be in [-2, 2]");
  }
  if (!InRange(o.cache_radius_m(), 1e-3, 0.5)) return Status::Error("sim_arm.cache_radius_m must be in (0, 0.5]");
  if (!InRange(o.cache_volume_m3(), 1e-7, 0.1)) return Status::Error("sim_arm.cache_volume_m3 must be in (0, 0.1]");
  if (!InRange(o.cache_packing_fraction(), 0.05, 1.0)) {
    return Status::Error("sim_arm.cache_packing_fraction must be in [0.05, 1]");
  }
  if (o.micro_image_size_px() < 8 || o.micro_image_size_px() > 2048) {
    return Status::Error("sim_arm.micro_image_size_px must be in [8, 2048]");
  }
  if (!InRange(o.micro_image_field_m(), 1e-3, 1.0)) return Status::Error("sim_arm.micro_image_field_m must be in (0, 1]");
  if (!InRange(o.micro_camera_max_range_m(), 0.01, 2.0)) {
    return Status::Error("sim_arm.micro_camera_max_range_m must be in [0.01, 2]");
  }
  if (!InRange(o.tray_pivot_x_m(), -1.0, 1.0) || !InRange(o.tray_pivot_z_m(), 0.0, 1.0)) {
    return Status::Error("sim_arm.tray_pivot_x_m must be in [-1, 1] and tray_pivot_z_m in [0, 1]");
  }
  if (!InRange(o.tray_link_m(), 0.01, 1.0)) return Status::Error("sim_arm.tray_link_m must be in [0.01, 1]");
  if (!InRange(o.tray_max_deg(), 1.0, 180.0)) return Status::Error("sim_arm.tray_max_deg must be in [1, 180]");
  if (!InRange(o.tray_speed_deg_per_s(), 1e-3, 180.0)) {
    return Status::Error("sim_arm.tray_speed_deg_per_s must be in (0, 180]");
  }
  if (!InRange(o.tray_pad_radius_m(), 0.0, 0.2)) return Status::Error("sim_arm.tray_pad_radius_m must be in [0, 0.2]");
  if (!InRange(o.abrader_spring_n_per_m(), 1.0, 1e7) || !InRange(o.abrader_spring_travel_m(), 0.0, 0.05)) {
    return Status::Error("sim_arm: abrader_spring_n_per_m must be in [1, 1e7] and abrader_spring_travel_m in [0, 0.05]");
  }
  if (!InRange(o.soil_burial_fraction(), 0.0, 1.0)) return Status::Error("sim_arm.soil_burial_fraction must be in [0, 1]");
  return Status::Ok();
}

}  // namespace rover
