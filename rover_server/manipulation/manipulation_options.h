#pragma once

#include <Eigen/Geometry>

#include "common/kinematics/micro_arm_ik.h"
#include "common/status/status.h"
#include "proto/manipulation.pb.h"

namespace rover {

// The arm autonomy's defaults, each justified in manipulation_options.cc.
proto::ManipulationOptions DefaultManipulationOptions();
// Defaults with `overrides` merged field by field; a non-empty overrides.joints replaces all five.
proto::ManipulationOptions ResolveManipulationOptions(const proto::ManipulationOptions& overrides);
// Checks every range once; the reason names the field.
Status ValidateManipulationOptions(const proto::ManipulationOptions& options);

MicroArmIkLimits IkLimitsFrom(const proto::ManipulationOptions& options);
Eigen::Isometry3d ToIsometry(const proto::RigidTransformOptions& t);
proto::RigidTransformOptions FromIsometry(const Eigen::Isometry3d& t);

}  // namespace rover
