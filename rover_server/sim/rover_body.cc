#include "rover_server/sim/rover_body.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rover_server/sim/world.h"

namespace rover {

double WheelContactHeight(const SimWorld& world, const Eigen::Vector2d& wheel_xy, const Eigen::Vector2d& heading) {
  // Five samples across the wheel's length: enough for the wheel to start climbing a rock when its
  // rim, not its axle, reaches it.
  constexpr int kSamples = 5;
  double axle_z = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < kSamples; ++i) {
    const double along_m = lsr::kWheelRadiusM * (2.0 * i / (kSamples - 1) - 1.0);
    const Eigen::Vector2d xy = wheel_xy + along_m * heading;
    const double rim_drop_m = std::sqrt(std::max(0.0, lsr::kWheelRadiusM * lsr::kWheelRadiusM - along_m * along_m));
    axle_z = std::max(axle_z, world.SurfaceHeight(xy.x(), xy.y()) + rim_drop_m);
  }
  return axle_z - lsr::kWheelRadiusM;
}

Eigen::Isometry3d PoseOnTerrain(const SimWorld& world, const Pose2& pose) {
  const Eigen::Vector2d heading(std::cos(pose.yaw_rad), std::sin(pose.yaw_rad));
  const Eigen::Vector2d left(-heading.y(), heading.x());
  const Eigen::Vector2d origin(pose.x_m, pose.y_m);
  const double front_x = lsr::kWheelXM[0];
  double side_z[2], side_pitch_rad[2];
  for (int side = 0; side < 2; ++side) {
    const double lateral_m = (side == 0 ? 0.5 : -0.5) * lsr::kTrackWidthM;
    double wheel_z[3];
    for (int w = 0; w < 3; ++w) {
      wheel_z[w] = WheelContactHeight(world, origin + lsr::kWheelXM[w] * heading + lateral_m * left, heading);
    }
    const double bogie_z = 0.5 * (wheel_z[1] + wheel_z[2]);
    // The rocker is the line from the bogie pivot to the front wheel; the body hangs on it.
    const double slope = (wheel_z[0] - bogie_z) / (front_x - lsr::kBogiePivotXM);
    side_z[side] = bogie_z + slope * (0.0 - lsr::kBogiePivotXM);
    side_pitch_rad[side] = std::atan(slope);
  }
  // Nose up is a negative rotation about the rover's y (left) axis.
  const double pitch_rad = -0.5 * (side_pitch_rad[0] + side_pitch_rad[1]);
  const double roll_rad = std::atan2(side_z[0] - side_z[1], lsr::kTrackWidthM);
  Eigen::Isometry3d T_world_rover = Eigen::Isometry3d::Identity();
  T_world_rover.linear() =
      (Eigen::AngleAxisd(pose.yaw_rad, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  T_world_rover.translation() = Eigen::Vector3d(pose.x_m, pose.y_m, 0.5 * (side_z[0] + side_z[1]));
  return T_world_rover;
}

}  // namespace rover
