#include "ground_station/gui/estimation_readout.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace rover::gui {
namespace {

std::optional<Pose2> ReadPose(const proto::Pose2D& p) {
  const Pose2 pose{p.x_m(), p.y_m(), p.yaw_rad()};
  if (!pose.IsFinite()) return std::nullopt;
  return pose;
}

std::optional<PositionCovariance> ReadCovariance(const proto::Telemetry& t) {
  if (t.estimate_covariance_size() != 9) return std::nullopt;
  for (double v : t.estimate_covariance()) {
    if (!std::isfinite(v)) return std::nullopt;
  }
  const double xx = t.estimate_covariance(0), xy = t.estimate_covariance(1);
  const double yx = t.estimate_covariance(3), yy = t.estimate_covariance(4);
  // The filter keeps its covariance symmetric; a tolerance for the rounding of its arithmetic.
  const double scale = std::max({std::abs(xx), std::abs(yy), 1e-12});
  if (std::abs(xy - yx) > 1e-6 * scale) return std::nullopt;
  if (xx < 0.0 || yy < 0.0 || xx * yy - xy * xy < -1e-9 * scale * scale) return std::nullopt;
  return PositionCovariance{xx, 0.5 * (xy + yx), yy};
}

std::string Format(const char* format, double a, double b = 0.0) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, format, a, b);
  return buffer;
}

}  // namespace

EstimationReadout ReadEstimation(const proto::Telemetry& t) {
  EstimationReadout readout;
  readout.estimate = ReadPose(t.estimate());
  if (t.has_dead_reckoned()) readout.dead_reckoned = ReadPose(t.dead_reckoned());
  if (t.has_ground_truth()) readout.truth = ReadPose(t.ground_truth());
  readout.covariance = ReadCovariance(t);
  return readout;
}

CovarianceEllipse EllipseOf(const PositionCovariance& c, double sigmas) {
  // Eigenvalues of [[a, b], [b, d]]: mean +- sqrt(half-difference^2 + b^2); the major axis at
  // atan2(2b, a - d) / 2.
  const double mean = 0.5 * (c.xx_m2 + c.yy_m2);
  const double half_difference = 0.5 * (c.xx_m2 - c.yy_m2);
  const double radius = std::hypot(half_difference, c.xy_m2);
  CovarianceEllipse ellipse;
  ellipse.major_m = sigmas * std::sqrt(std::max(0.0, mean + radius));
  ellipse.minor_m = sigmas * std::sqrt(std::max(0.0, mean - radius));
  ellipse.major_axis_rad = 0.5 * std::atan2(2.0 * c.xy_m2, c.xx_m2 - c.yy_m2);
  return ellipse;
}

std::string RegistrationLine(const proto::Telemetry& t) {
  if (t.estimate_covariance_size() == 0) return "no estimator: the pose is dead reckoning alone";
  const proto::RegistrationStatus& r = t.registration();
  std::string line;
  std::string summary = r.summary();
  if (!r.registered()) {
    line = "registration: none yet";
  } else {
    line = Format(r.fused() ? "registration fused (%.1f ms)" : "registration refused (%.1f ms)", r.time_ms());
    // The estimator's refusals begin by saying so; the line already has.
    const std::string said = "registration refused: ";
    if (summary.compare(0, said.size(), said) == 0) summary.erase(0, said.size());
  }
  if (!summary.empty()) line += ": " + summary;
  line += Format("   |   accepted %.0f, refused %.0f", r.accepted_total(), r.refused_total());
  return line;
}

}  // namespace rover::gui
