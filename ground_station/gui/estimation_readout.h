#pragma once

#include <optional>
#include <string>

#include "common/geometry/pose2.h"
#include "proto/telemetry.pb.h"

namespace rover::gui {

// The position block of the EKF's covariance (over x_m, y_m), in m^2.
struct PositionCovariance {
  double xx_m2 = 0.0;
  double xy_m2 = 0.0;
  double yy_m2 = 0.0;
};

// An n-sigma ellipse of a PositionCovariance: semi-axes along its principal directions, the major
// one at `major_axis_rad` counter-clockwise from +x.
struct CovarianceEllipse {
  double major_m = 0.0;
  double minor_m = 0.0;
  double major_axis_rad = 0.0;
};

// What the map and the error plot draw from one telemetry message, checked at the wire: a pose
// with a non-finite component, or a covariance that is not 9 finite entries with a symmetric,
// positive semi-definite position block, is left out (not drawn) rather than drawn wrong.
struct EstimationReadout {
  std::optional<Pose2> estimate;
  std::optional<Pose2> dead_reckoned;
  std::optional<Pose2> truth;
  std::optional<PositionCovariance> covariance;
};

EstimationReadout ReadEstimation(const proto::Telemetry& telemetry);

// The `sigmas`-sigma ellipse of `covariance` (closed-form eigen decomposition of the 2x2 block).
CovarianceEllipse EllipseOf(const PositionCovariance& covariance, double sigmas);

// One line on the last registration: fused or refused with the estimator's summary, and the
// accepted / refused totals; or that no filter runs.
std::string RegistrationLine(const proto::Telemetry& telemetry);

}  // namespace rover::gui
