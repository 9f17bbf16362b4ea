#pragma once

#include <vector>

#include <QPointF>

#include "common/geometry/pose2.h"
#include "proto/navigation.pb.h"

namespace rover::gui {

// The potential-flow field round the rover as the rover's planner builds it (thesis 3.4.1), from
// what the telemetry says (the goal, the obstacles, the planner) and the yard of the Welcome,
// with the rover's own planning library, so the console draws the streamlines the rover follows.
struct NavField {
  std::vector<std::vector<QPointF>> streamlines;  // yard metres, each from its seed to its end
  std::vector<std::vector<QPointF>> boundaries;   // the bodies as the flow models them (grown)
};

// Nothing when no goal is set or the planner refuses it (the goal inside an obstacle, outside the
// yard). `planner` "thesis" takes the thesis's options, anything else the improved defaults.
NavField ComputeNavField(const proto::NavigationStatus& status, const proto::YardOutline& yard, const Pose2& rover);

}  // namespace rover::gui
