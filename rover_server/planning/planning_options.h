#pragma once

#include <vector>

#include "common/status/status.h"
#include "proto/planning.pb.h"

namespace rover {

// The thesis's planners as published (3.2, 3.4.1) with the improvements on, the rover's size
// from the simulator's body geometry: deploy/config/planning.textproto holds the same values and
// PlanningDefaultsTest keeps the two equal.
proto::PlanningOptions DefaultPlanningOptions();
// The thesis's planners exactly: no pit detection, no look-ahead, no growth, no merging, no
// escape (the baseline every improvement is measured against).
proto::PlanningOptions ThesisPlanningOptions();
// Checks every range once; the message names the field.
Status ValidatePlanningOptions(const proto::PlanningOptions& options);

// The reactive avoider's swept headings in degrees (CCW+), straight ahead first.
std::vector<double> CandidateHeadingsDeg(const proto::ReactiveAvoiderOptions& reactive);

// Half the diagonal of frontal_width_m x length_m: the circle the rover sweeps turning in place.
double RoverRadiusM(const proto::PlanningRoverGeometry& rover);

}  // namespace rover
