#include "rover_server/planning/step_decision.h"

#include <utility>

namespace rover {

StepDecision StepDecision::Forward(double distance_m, std::string why) {
  StepDecision d;
  d.action = Action::kForward;
  d.distance_m = distance_m;
  d.why = std::move(why);
  return d;
}

StepDecision StepDecision::Turn(double turn_rad, std::string why) {
  StepDecision d;
  d.action = Action::kTurn;
  d.turn_rad = turn_rad;
  d.why = std::move(why);
  return d;
}

StepDecision StepDecision::Stop(std::string why, bool refusal) {
  StepDecision d;
  d.action = Action::kStop;
  d.why = std::move(why);
  d.refusal = refusal;
  return d;
}

StepDecision StepDecision::Arrived(std::string why) {
  StepDecision d;
  d.action = Action::kArrived;
  d.why = std::move(why);
  return d;
}

const char* ActionName(StepDecision::Action action) {
  switch (action) {
    case StepDecision::Action::kForward: return "forward";
    case StepDecision::Action::kTurn: return "turn";
    case StepDecision::Action::kStop: return "stop";
    case StepDecision::Action::kArrived: return "arrived";
  }
  return "?";
}

}  // namespace rover
