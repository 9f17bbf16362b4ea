#pragma once

#include <functional>

#include <Eigen/Geometry>

#include "common/geometry/pose2.h"
#include "rover_server/hardware/ground_truth.h"
#include "rover_server/sim/world.h"

namespace rover {

// The rover body's 3D pose now, T_world_rover (rover frame: x forward, y left, z up, origin on
// the ground under the body centre). The arm and the tray need it to put their tips in the world.
using RoverPoseProvider = std::function<Eigen::Isometry3d()>;

// T_world_rover for a rover standing at `pose` on the terrain: origin on the ground under the
// body centre, z along the terrain normal there. A stand-in for the body model's PoseOnTerrain
// (being written in rover_body.h); the yard's relief tilts the body by a few degrees at most.
Eigen::Isometry3d RoverPoseOnGround(const SimWorld& world, const Pose2& pose);
// Follows a drive's true pose on the world's terrain. Both must outlive the provider.
RoverPoseProvider FollowTruePose(const SimWorld* world, const GroundTruthInterface* truth);

}  // namespace rover
