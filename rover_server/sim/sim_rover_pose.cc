#include "rover_server/sim/sim_rover_pose.h"

#include <cmath>
#include <optional>

namespace rover {

Eigen::Isometry3d RoverPoseOnGround(const SimWorld& world, const Pose2& pose) {
  const Eigen::Vector3d z = world.GroundNormal(pose.x_m, pose.y_m);
  const Eigen::Vector3d heading(std::cos(pose.yaw_rad), std::sin(pose.yaw_rad), 0.0);
  const Eigen::Vector3d x = (heading - heading.dot(z) * z).normalized();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear().col(0) = x;
  t.linear().col(1) = z.cross(x);
  t.linear().col(2) = z;
  t.translation() = Eigen::Vector3d(pose.x_m, pose.y_m, world.GroundHeight(pose.x_m, pose.y_m));
  return t;
}

RoverPoseProvider FollowTruePose(const SimWorld* world, const GroundTruthInterface* truth) {
  return [world, truth] {
    const std::optional<Pose2> pose = truth->TruePose();
    return RoverPoseOnGround(*world, pose ? *pose : world->start_pose());
  };
}

}  // namespace rover
