#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "proto/estimation.pb.h"
#include "rover_server/estimation/dual_quaternion_solver.h"

namespace rover {

// What one registration found and how far to trust it. `motion` carries source points onto the
// target: p_target = R p_source + T.
struct RegistrationResult {
  RigidMotion motion;
  double residual_m = 0.0;         // RMS distance of the final pairs
  int pairs = 0;                   // pairs of the final iteration
  int iterations = 0;
  bool converged = false;          // the motion stopped changing before max_iterations
  bool accepted = false;           // passed every refusal test; only then is it a measurement
  std::string refusal;             // why it was refused, for events and logs
  // Refused because it moved the guess beyond max_correction_*: the maps agree on a motion far
  // from the odometry's (a stuck or slipping rover, when the maps are good).
  bool correction_too_large = false;
  // Refused because the maps do not constrain the motion (too few points, degenerate pairs, too
  // little information in some direction): no evidence against the odometry, only none for it.
  bool underdetermined = false;
  double resolution_m = 0.0;       // D, as used
  double max_distance_m = 0.0;     // the last D_max
  // Covariance of the planar motion (x, y, yaw) the pairs support, from the point-to-plane
  // information of the final pairs scaled by the residual; and that information's weakest
  // eigenvalue (m^-2 per pair), small when the maps constrain the motion in too few directions.
  Eigen::Matrix3d planar_covariance = Eigen::Matrix3d::Identity();
  double min_information = 0.0;
  double time_ms = 0.0;
};

// The thesis's defaults (3.3.1 and Zhang 1994), validated.
proto::RegistrationOptions DefaultRegistrationOptions();

// Zhang's iterative closest points (thesis 3.3.1): closest points through a k-d tree, the adaptive
// distance threshold D_max from the mean and deviation of the matched distances (four cases on the
// map resolution D, xi from the distance histogram), each iteration's motion in closed form with
// dual quaternions, iterated until the motion stops changing. Full 6-DOF.
//
// The target's k-d tree is built once, so one target can register many sources, one at a time:
// the target's normals are fitted lazily and cached, so Register is not safe from two threads.
class IcpRegistration {
 public:
  // `range_sigma_m` (optional, one per target point) weights pairs when the options ask for it.
  IcpRegistration(const proto::RegistrationOptions& options, std::vector<Eigen::Vector3f> target,
                  std::vector<float> range_sigma_m = {});
  ~IcpRegistration();
  IcpRegistration(const IcpRegistration&) = delete;
  IcpRegistration& operator=(const IcpRegistration&) = delete;

  // `initial` is the guess of the motion (for successive maps: the commanded motion). Non-finite
  // points are dropped; too few points, a diverging or ill-conditioned solution, or a large
  // correction of the guess come back refused with the reason.
  RegistrationResult Register(const std::vector<Eigen::Vector3f>& source, const Eigen::Isometry3d& initial,
                              const std::vector<float>& source_range_sigma_m = {}) const;

  std::size_t target_size() const;
  // The average distance from a target point to its closest neighbour (thesis: the map's
  // resolution D), measured on up to 512 points spread over the map.
  double MeasuredResolution() const;

 private:
  struct Index;
  proto::RegistrationOptions options_;
  std::unique_ptr<Index> index_;
};

// Zhang's xi: of the distances of the current pairs, the valley after the histogram's first peak;
// `bins` over [0, max_m]. Returns max_m when the histogram has no such valley.
double HistogramValley(const std::vector<double>& distances_m, double max_m, int bins = 16);

// The adaptive threshold's four cases (thesis 3.3.1) on mean `mu`, deviation `sigma`, resolution D.
double AdaptiveMaxDistance(double mu, double sigma, double resolution_m, double xi_m);

// The planar motion (x, y, yaw about z) of a 3-D rigid motion, yaw from the rotated x axis.
Eigen::Vector3d PlanarMotion(const RigidMotion& motion);

}  // namespace rover
