#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "common/status/status.h"

namespace rover {

class SimSkyCamera;
class SimWorld;

// TUM trajectory format (t x y z qx qy qz qw), the planar pose at z = 0.
Status WriteTumTrajectory(const std::string& path, const std::vector<double>& stamps_s, const std::vector<Pose2>& poses);

struct LocalizationPlot {
  std::string title;
  std::vector<Pose2> truth, ekf, dead_reckoned;
  std::vector<Eigen::Matrix3d> covariances;  // of the EKF, one per pose (drawn as 2-sigma ellipses)
  std::optional<Eigen::Vector2d> goal_xy;
};

// The tracks over the sky camera's view of the yard, like thesis figs. 4.9-4.12: truth white,
// EKF green with its 2-sigma ellipses every few steps, dead reckoning red.
Status WriteTrackOverSky(const SimSkyCamera& sky, const SimWorld& world, const LocalizationPlot& plot,
                         const std::string& png_path);

// Position error against the iteration for the EKF and dead reckoning.
Status WriteErrorPlot(const std::string& title, const std::vector<double>& ekf_error_m,
                      const std::vector<double>& dr_error_m, const std::string& png_path);

}  // namespace rover
