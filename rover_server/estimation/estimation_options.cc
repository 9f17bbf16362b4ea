#include "rover_server/estimation/estimation_options.h"

#include <cmath>
#include <string>

#include "rover_server/estimation/icp_registration.h"

namespace rover {
namespace {

Status Positive(double value, const char* name) {
  if (std::isfinite(value) && value > 0.0) return Status::Ok();
  return Status::Error(std::string(name) + " must be positive, is " + std::to_string(value));
}

Status NonNegative(double value, const char* name) {
  if (std::isfinite(value) && value >= 0.0) return Status::Ok();
  return Status::Error(std::string(name) + " must be zero or positive, is " + std::to_string(value));
}

}  // namespace

proto::EkfOptions DefaultEkfOptions() {
  proto::EkfOptions o;
  // The simulated drive slips 4-40% forward with soft soil and snags now and then, drifts its
  // heading 5 deg/m and under-rotates turns by 5-35% (docs/simulator.md): sigmas that cover that.
  o.set_sigma_along_per_m(0.25);
  o.set_sigma_across_per_m(0.08);
  o.set_sigma_heading_rad_per_m(0.12);
  o.set_sigma_turn_rad_per_rad(0.2);
  o.set_sigma_floor_m(0.01);
  o.set_sigma_floor_rad(0.005);
  o.set_gain_x(1.9);  // thesis 4.4's roaming trial
  o.set_gain_y(1.9);
  o.set_gain_phi(1.2);
  o.set_chi2_gate(11.34);  // 99% of chi-square with 3 degrees of freedom
  o.set_initial_sigma_m(0.001);
  o.set_initial_sigma_rad(0.001);
  o.set_measurement(proto::VISION_THESIS);
  return o;
}

proto::EstimationOptions DefaultEstimationOptions() {
  proto::EstimationOptions o;
  o.set_enabled(true);
  *o.mutable_registration() = DefaultRegistrationOptions();
  *o.mutable_ekf() = DefaultEkfOptions();
  o.set_target(proto::REGISTER_PREVIOUS_MAP);
  o.set_voxel_m(0.0);
  o.set_vision_covariance_scale(1.0);
  o.set_vision_sigma_floor_m(0.002);
  o.set_vision_sigma_floor_rad(0.001);
  o.set_source(proto::TERRAIN_MAP_ICP);
  proto::CorrespondenceOptions* c = o.mutable_correspondences();
  c->set_ransac_iterations(200);
  c->set_inlier_distance_m(0.02);
  c->set_min_inliers(12);
  c->set_min_inlier_fraction(0.3);
  c->set_seed(1);
  return o;
}

Status ValidateEstimationOptions(const proto::EstimationOptions& options) {
  const proto::RegistrationOptions& r = options.registration();
  const proto::EkfOptions& e = options.ekf();
  for (const Status& s : {
           r.max_iterations() > 0 ? Status::Ok() : Status::Error("registration.max_iterations must be at least 1"),
           Positive(r.converged_translation_m(), "registration.converged_translation_m"),
           Positive(r.converged_rotation_deg(), "registration.converged_rotation_deg"),
           NonNegative(r.resolution_m(), "registration.resolution_m"),
           NonNegative(r.xi_m(), "registration.xi_m"),
           NonNegative(r.initial_max_distance_m(), "registration.initial_max_distance_m"),
           r.min_pairs() >= 3 ? Status::Ok() : Status::Error("registration.min_pairs must be at least 3"),
           Positive(r.max_residual_m(), "registration.max_residual_m"),
           Positive(r.max_correction_m(), "registration.max_correction_m"),
           Positive(r.max_correction_deg(), "registration.max_correction_deg"),
           NonNegative(r.max_range_m(), "registration.max_range_m"),
           NonNegative(r.min_information(), "registration.min_information"),
           r.metric() != proto::ERROR_METRIC_UNSPECIFIED ? Status::Ok() : Status::Error("registration.metric must be set"),
           r.normal_neighbours() >= 3 && r.normal_neighbours() <= 32
               ? Status::Ok()
               : Status::Error("registration.normal_neighbours must be 3-32"),
           NonNegative(e.sigma_along_per_m(), "ekf.sigma_along_per_m"),
           NonNegative(e.sigma_across_per_m(), "ekf.sigma_across_per_m"),
           NonNegative(e.sigma_heading_rad_per_m(), "ekf.sigma_heading_rad_per_m"),
           NonNegative(e.sigma_turn_rad_per_rad(), "ekf.sigma_turn_rad_per_rad"),
           Positive(e.sigma_floor_m(), "ekf.sigma_floor_m"),
           Positive(e.sigma_floor_rad(), "ekf.sigma_floor_rad"),
           Positive(e.gain_x(), "ekf.gain_x"),
           Positive(e.gain_y(), "ekf.gain_y"),
           Positive(e.gain_phi(), "ekf.gain_phi"),
           Positive(e.chi2_gate(), "ekf.chi2_gate"),
           Positive(e.initial_sigma_m(), "ekf.initial_sigma_m"),
           Positive(e.initial_sigma_rad(), "ekf.initial_sigma_rad"),
           e.measurement() != proto::VISION_MEASUREMENT_UNSPECIFIED ? Status::Ok()
                                                                    : Status::Error("ekf.measurement must be set"),
           options.target() != proto::REGISTRATION_TARGET_UNSPECIFIED ? Status::Ok()
                                                                      : Status::Error("target must be set"),
           NonNegative(options.voxel_m(), "voxel_m"),
           Positive(options.vision_covariance_scale(), "vision_covariance_scale"),
           Positive(options.vision_sigma_floor_m(), "vision_sigma_floor_m"),
           Positive(options.vision_sigma_floor_rad(), "vision_sigma_floor_rad"),
           options.source() != proto::REGISTRATION_SOURCE_UNSPECIFIED ? Status::Ok() : Status::Error("source must be set"),
           options.correspondences().ransac_iterations() > 0 ? Status::Ok()
                                                             : Status::Error("correspondences.ransac_iterations must be > 0"),
           Positive(options.correspondences().inlier_distance_m(), "correspondences.inlier_distance_m"),
           options.correspondences().min_inliers() >= 3 ? Status::Ok()
                                                        : Status::Error("correspondences.min_inliers must be at least 3"),
           NonNegative(options.correspondences().min_inlier_fraction(), "correspondences.min_inlier_fraction"),
       }) {
    if (!s.ok()) return Status::Error("estimation options: " + s.message());
  }
  return Status::Ok();
}

}  // namespace rover
