#include "rover_server/behaviors/safety_options.h"

#include <cmath>

namespace rover {
namespace {
bool In(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }
}  // namespace

proto::SafetyOptions DefaultSafetyOptions() {
  proto::SafetyOptions o;
  o.set_enabled(true);
  // The simulated drive loses 5-45% to slip (docs/simulator.md): half is past the softest soil.
  o.set_min_progress_fraction(0.5);
  // Heading drift (5 deg/m) and rock kicks (2 deg) stay under it on a 20 cm step; snags slew up to 10.
  o.set_max_heading_error_deg(8.0);
  o.set_back_off_m(0.10);
  o.set_retry_turn_deg(30.0);
  o.set_max_recoveries(2);
  o.set_max_refused_registrations(3);
  o.set_look_every_increment(true);
  o.set_hazard_height_m(0.065);  // thesis 3.2: half a wheel
  // From the centre: the body's front half (0.30), one 0.20 m step and 5 cm. The planner looks
  // farther; this is the last check before a step, and it must not stop a step that ends clear.
  o.set_hazard_lookahead_m(0.55);
  o.set_hazard_half_width_m(0.30);
  o.set_hazard_min_points(8);
  o.set_max_image_noise_sigma(10.0);
  return o;
}

Status ValidateSafetyOptions(const proto::SafetyOptions& o) {
  if (!o.enabled()) return Status::Ok();
  if (!In(o.min_progress_fraction(), 1e-3, 0.999)) return Status::Error("safety.min_progress_fraction must be in (0, 1)");
  if (!In(o.max_heading_error_deg(), 0.1, 90.0)) return Status::Error("safety.max_heading_error_deg must be in (0, 90]");
  if (!In(o.back_off_m(), 0.0, 1.0)) return Status::Error("safety.back_off_m must be in [0, 1] m");
  if (!In(o.retry_turn_deg(), 1.0, 90.0)) return Status::Error("safety.retry_turn_deg must be in [1, 90] deg");
  if (o.max_recoveries() > 10) return Status::Error("safety.max_recoveries must be at most 10");
  if (o.max_refused_registrations() < 1) return Status::Error("safety.max_refused_registrations must be >= 1");
  if (!In(o.hazard_height_m(), 0.005, 1.0)) return Status::Error("safety.hazard_height_m must be in (0, 1] m (thesis: 0.065)");
  if (!In(o.hazard_lookahead_m(), 0.05, 3.0)) return Status::Error("safety.hazard_lookahead_m must be in (0, 3] m");
  if (!In(o.hazard_half_width_m(), 0.05, 2.0)) return Status::Error("safety.hazard_half_width_m must be in (0, 2] m");
  if (o.hazard_min_points() < 1) return Status::Error("safety.hazard_min_points must be >= 1");
  if (!In(o.max_image_noise_sigma(), 0.1, 128.0)) return Status::Error("safety.max_image_noise_sigma must be in (0, 128]");
  return Status::Ok();
}

}  // namespace rover
