#pragma once

// Pieces the routines share; not part of the library's interface.

#include <string>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "rover_server/manipulation/arm_controller.h"
#include "rover_server/manipulation/routines.h"

namespace rover::routine_internal {

// Finite, inside a sane box, and not under the rover's body (the arm would reach into its own
// wheels, and the cameras cannot see there).
ArmStatus CheckPoint(const ArmController& arm, const Eigen::Vector3d& p_rover_m, const char* what);

// The sample's centre as best the routine can tell: the located point lies on the rock's near
// side (the cameras saw it), so the centre is further along the line of sight, by most of a
// radius. `size_m` 0 means the nominal size.
Eigen::Vector3d CentreEstimate(const ArmController& arm, const RoutineTarget& target);
double DiameterOrNominal(const ArmController& arm, const RoutineTarget& target);

// Tracks one routine's bookkeeping: the console's activity, duration, peak strain.
class RoutineScope {
 public:
  RoutineScope(ArmController& arm, const std::string& name, const RoutineControl& control);
  ~RoutineScope();
  void Phase(const std::string& phase, double progress);
  // Fills the result's routine, duration and peak strain, and on failure brings the arm back
  // safely (tool lifted clear, stowed) unless it was stopped on request.
  RoutineOutcome Finish(ArmStatus status, proto::ArmRoutineResult result, ArmTool tool);

 private:
  ArmController& arm_;
  std::string name_;
  const RoutineControl& control_;
  double start_s_;
};

// Lifts `tool` straight up by `height_m` (as far as it can) and stows, whatever the strain says:
// moving away from the contact is what relieves it.
void Retreat(ArmController& arm, ArmTool tool, double height_m);

// Homes first if the arm has not been.
ArmStatus EnsureHomed(ArmController& arm, const RoutineControl& control);

// The micro-camera over a rock (thesis 2.1.2's close-range camera used as a positioning sensor):
// looks down at `guess` from `lens_height_m` above `z_m`, finds the rock in the close-up by its
// colour against the soil, learns how the image moves with the end effector from two 4 mm test
// moves, and moves until the rock's centroid is at the image's centre. `centre` is where the
// camera's central ray then meets the rock (at height z_m), `on_rock` whether the centre pixel is
// rock. Fails with the reason when there is no rock in view.
struct RockSighting {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  cv::Mat image;
  bool on_rock = false;
};
StatusOr<RockSighting> CentreOnRock(ArmController& arm, const Eigen::Vector3d& guess, double z_m, double lens_height_m,
                                    int passes, const RoutineControl& control);

std::string Format(const char* format, double a = 0, double b = 0, double c = 0, double d = 0);
inline const Eigen::Vector3d kDown(0.0, 0.0, -1.0);

}  // namespace rover::routine_internal
