#pragma once

#include <vector>

#include <Eigen/Core>

#include "proto/estimation.pb.h"
#include "rover_server/estimation/icp_registration.h"

namespace rover {

// The rigid motion carrying source[i] onto target[i] for pairs known to belong together (features
// tracked between two stereo pairs), robust to wrong pairs: RANSAC over dual-quaternion solutions
// of three pairs, the largest consensus refitted by dual quaternions. The result reads like a
// terrain-map registration's: pairs = inliers, residual = their RMS distance, a covariance from
// the inliers' geometry, refused with the reason when too few agree.
RegistrationResult RegisterCorrespondences(const std::vector<Eigen::Vector3f>& source,
                                           const std::vector<Eigen::Vector3f>& target,
                                           const proto::CorrespondenceOptions& options);

}  // namespace rover
