#pragma once

#include <array>

#include <Eigen/Geometry>

#include "common/geometry/pose2.h"

namespace rover {

class SimWorld;

// The LSR rover's body as the simulator sees it (thesis 2.1.1: six wheels, skid-steered,
// rocker-bogie). The thesis gives no dimensions; these are plausible for a rover of its class and
// the rest of the simulator is built on them.
//
// Rover frame: x forward, y left, z up; origin on the ground plane under the body centre (midway
// between the middle wheels). A Pose2 of the rover is this frame's projection on the yard.
namespace lsr {

inline constexpr double kWheelRadiusM = 0.065;
inline constexpr double kWheelWidthM = 0.05;
// Lateral distance between the left and right wheel centres.
inline constexpr double kTrackWidthM = 0.40;
// Wheel-axle positions along x: front (on the rocker), middle and rear (on the bogie).
inline constexpr std::array<double, 3> kWheelXM = {0.25, 0.0, -0.25};
// The bogie carries the middle and rear wheels and pivots on the rocker midway between them.
inline constexpr double kBogiePivotXM = -0.125;

// The warm electronics box, the body that the sky camera sees from above.
inline constexpr double kBodyLengthM = 0.60;
inline constexpr double kBodyWidthM = 0.30;
inline constexpr double kBodyBottomZM = 0.12;  // ground clearance
inline constexpr double kBodyTopZM = 0.30;

// The white cross on the body top that the sky-camera ground truth is read from (thesis 4.3);
// its centre is straight above the rover-frame origin.
inline constexpr double kCrossBarLengthM = 0.24;
inline constexpr double kCrossBarWidthM = 0.04;

}  // namespace lsr

// The 3D pose T_world_rover of a rover standing at `pose` on the yard: z, roll and pitch follow the
// surface (ground and rocks, SimWorld::SurfaceHeight) under the six wheels through the rocker-bogie:
// each bogie averages its two wheels, each rocker its front wheel and bogie, and the body takes the
// mean of the two rockers' pitch and the height difference across the track as roll. x, y and yaw
// are those of `pose`.
Eigen::Isometry3d PoseOnTerrain(const SimWorld& world, const Pose2& pose);

// Height of a wheel's axle above the surface datum where it stands: the highest a wheel disc of
// kWheelRadiusM, rolled along the heading, must sit to clear the surface profile, minus its radius.
// On level ground this is the ground height; against a rock it is where the wheel has climbed.
double WheelContactHeight(const SimWorld& world, const Eigen::Vector2d& wheel_xy, const Eigen::Vector2d& heading);

}  // namespace rover
