#include "rover_server/behaviors/drive_options.h"

#include <cmath>

namespace rover {
namespace {
bool Positive(double v) { return std::isfinite(v) && v > 0.0; }
}  // namespace

Status ValidateDriveOptions(const proto::DriveOptions& options) {
  if (!Positive(options.max_distance_m())) return Status::Error("drive.max_distance_m must be > 0");
  if (!Positive(options.max_rotation_deg()) || options.max_rotation_deg() > 360.0) {
    return Status::Error("drive.max_rotation_deg must be in (0, 360]");
  }
  if (!Positive(options.increment_m())) {
    return Status::Error("drive.increment_m must be > 0 (thesis: 0.20)");
  }
  if (!Positive(options.increment_deg())) {
    return Status::Error("drive.increment_deg must be > 0 (thesis: 10)");
  }
  return Status::Ok();
}

}  // namespace rover
