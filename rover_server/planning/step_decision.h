#pragma once

#include <string>

namespace rover {

// One bang-bang step as the thesis drives it (2.1.1, 3.2, 3.4.1): go forward a distance, turn in
// place by an angle, stop, or say the goal is reached. The planners decide one step at a time
// and are asked again after it, from the new estimate and the new terrain map.
struct StepDecision {
  enum class Action { kForward, kTurn, kStop, kArrived };

  Action action = Action::kStop;
  double distance_m = 0.0;  // kForward: > 0, metres along the rover's heading; 0 otherwise
  double turn_rad = 0.0;    // kTurn: signed, counter-clockwise positive (a left turn); 0 otherwise
  std::string why;          // a sentence for logs and the operator: why this step (or the refusal)

  // What the planner aimed for, for the console (NaN when it has none): the heading it wants in
  // the world frame (flow) or the rover frame (reactive), and the heading error it acted on.
  double desired_heading_rad = 0.0;
  double heading_error_rad = 0.0;
  // True when the decision is a refusal that will not go away by itself (the goal inside an
  // obstacle, outside the yard, a bad estimate): a routine should fail with `why`.
  bool refusal = false;

  static StepDecision Forward(double distance_m, std::string why);
  static StepDecision Turn(double turn_rad, std::string why);
  static StepDecision Stop(std::string why, bool refusal = false);
  static StepDecision Arrived(std::string why);
};

const char* ActionName(StepDecision::Action action);

}  // namespace rover
