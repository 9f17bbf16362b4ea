// The executive's boundary: its options' defaults and checks, and an autonomy_start request
// validated with its defaults resolved before anything moves.
#include <cmath>
#include <cstdio>

#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/executive.h"
#include "rover_server/planning/planning_options.h"

namespace rover {
namespace {

std::string Fmt(const char* format, double a = 0, double b = 0, double c = 0) {
  char text[240];
  std::snprintf(text, sizeof(text), format, a, b, c);
  return text;
}

BehaviorOrRejection Reject(proto::Reason reason, std::string message) {
  return {nullptr, reason, "autonomy start: " + std::move(message)};
}

constexpr double kMaxDurationS = 7.0 * 24 * 3600;  // a week of rover time
constexpr double kMaxInterest = 1e6;

}  // namespace

std::string SampleModuleName(proto::SampleModule module) {
  switch (module) {
    case proto::SAMPLE_MODULE_OFF:
      return "off";
    case proto::SAMPLE_MODULE_ACQUIRE:
      return "acquire";
    case proto::SAMPLE_MODULE_IMAGE:
      return "image";
    case proto::SAMPLE_MODULE_ABRADE:
      return "abrade";
    case proto::SAMPLE_MODULE_DEPLOY:
      return "deploy";
    default:
      return "default";
  }
}

proto::ExecutiveOptions DefaultExecutiveOptions() {
  proto::ExecutiveOptions o;
  o.set_module(proto::SAMPLE_MODULE_ACQUIRE);  // the thesis's first behavior (4.6)
  o.set_default_max_steps(172);                // section 4.6's run
  o.set_log_length(20);
  // The workspace's centre line is 0.5 m ahead of the rover's centre (x 0.38-0.62 m).
  o.set_approach_distance_m(0.5);
  o.set_max_approach_steps(8);
  o.set_retry_exclusion_m(0.05);
  o.set_dead_reckon_when_featureless(true);
  return o;
}

proto::ExecutiveOptions ResolveExecutiveOptions(const proto::ExecutiveOptions& overrides) {
  proto::ExecutiveOptions o = DefaultExecutiveOptions();
  o.MergeFrom(overrides);
  return o;
}

Status ValidateExecutiveOptions(const proto::ExecutiveOptions& o) {
  if (o.module() == proto::SAMPLE_MODULE_DEFAULT || !proto::SampleModule_IsValid(o.module())) {
    return Status::Error("executive.module must name a module (off, acquire, image, abrade, deploy)");
  }
  if (o.default_max_steps() < 1 || o.default_max_steps() > 2000) {
    return Status::Error(Fmt("executive.default_max_steps %.0f must be in 1..2000", o.default_max_steps()));
  }
  if (o.log_length() < 1 || o.log_length() > 200) {
    return Status::Error(Fmt("executive.log_length %.0f must be in 1..200", o.log_length()));
  }
  if (!std::isfinite(o.approach_distance_m()) || o.approach_distance_m() <= 0.0 || o.approach_distance_m() > 2.0) {
    return Status::Error(Fmt("executive.approach_distance_m %g must be in (0, 2] m", o.approach_distance_m()));
  }
  if (o.max_approach_steps() < 1 || o.max_approach_steps() > 50) {
    return Status::Error(Fmt("executive.max_approach_steps %.0f must be in 1..50", o.max_approach_steps()));
  }
  if (!std::isfinite(o.retry_exclusion_m()) || o.retry_exclusion_m() < 0.0 || o.retry_exclusion_m() > 1.0) {
    return Status::Error(Fmt("executive.retry_exclusion_m %g must be in [0, 1] m", o.retry_exclusion_m()));
  }
  return Status::Ok();
}

BehaviorOrRejection MakeExecutiveBehavior(const proto::Command& command, const ExecutiveSetup& setup,
                                          const proto::InterestOptions& interest) {
  if (command.kind_case() != proto::Command::kAutonomyStart) {
    return Reject(proto::REASON_UNKNOWN_COMMAND, "not an autonomy_start command");
  }
  if (!setup.navigation.services) return Reject(proto::REASON_INTERNAL, "navigation is not configured on this server");
  proto::AutonomyStart r = command.autonomy_start();
  const NavigationRoutineLimits& limits = setup.navigation.limits;

  if (!proto::SampleModule_IsValid(r.module())) {
    return Reject(proto::REASON_OUT_OF_RANGE, Fmt("unknown sample module %.0f", r.module()));
  }
  if (r.module() == proto::SAMPLE_MODULE_DEFAULT) r.set_module(setup.options.module());
  if (r.module() != proto::SAMPLE_MODULE_OFF && (!setup.arm || !setup.arm->controller)) {
    return Reject(proto::REASON_HARDWARE_FAULT, "the sample module '" + SampleModuleName(r.module()) +
                                                    "' needs MicroArm-I and this rover has none (use --acquire off)");
  }
  if (r.max_steps() > limits.max_steps_limit) {
    return Reject(proto::REASON_OUT_OF_RANGE,
                  Fmt("max_steps %.0f out of range: must be 1..%.0f (0: the default)", r.max_steps(), limits.max_steps_limit));
  }
  if (r.max_steps() == 0) r.set_max_steps(setup.options.default_max_steps());
  if (!std::isfinite(r.max_duration_s()) || r.max_duration_s() < 0.0 || r.max_duration_s() > kMaxDurationS) {
    return Reject(proto::REASON_OUT_OF_RANGE,
                  Fmt("max_duration_s %g out of range: must be in [0, %g] s (0: no limit)", r.max_duration_s(), kMaxDurationS));
  }
  if (!std::isfinite(r.interest_threshold()) || r.interest_threshold() < 0.0 || r.interest_threshold() > kMaxInterest) {
    return Reject(proto::REASON_OUT_OF_RANGE,
                  Fmt("interest threshold %g out of range: must be > 0 and finite (0: the configured %g)",
                      r.interest_threshold(), interest.threshold()));
  }
  if (r.interest_threshold() == 0.0) r.set_interest_threshold(interest.threshold());
  if (!std::isfinite(r.beta()) || r.beta() < 0.0 || r.beta() > kMaxInterest) {
    return Reject(proto::REASON_OUT_OF_RANGE,
                  Fmt("beta %g out of range: must be > 0 and finite (0: the configured %g)", r.beta(), interest.beta()));
  }
  if (r.beta() == 0.0) r.set_beta(interest.beta());

  ExecutiveSetup chosen = setup;
  if (r.planner() == proto::PLANNER_THESIS) {
    proto::PlanningOptions thesis = ThesisPlanningOptions();
    *thesis.mutable_rover() = setup.navigation.planning.rover();
    *thesis.mutable_map_obstacles() = setup.navigation.planning.map_obstacles();
    chosen.navigation.planning = thesis;
  }
  if (r.has_goal()) {
    // The goal as goto checks it: finite, inside the yard, outside every operator obstacle.
    proto::Command go;
    go.mutable_goto_()->set_x_m(r.goal().x_m());
    go.mutable_goto_()->set_y_m(r.goal().y_m());
    go.mutable_goto_()->set_tolerance_m(r.goal_tolerance_m());
    go.mutable_goto_()->set_planner(r.planner());
    BehaviorOrRejection checked = MakeNavigationBehavior(go, setup.navigation);
    if (!checked.behavior) return Reject(checked.reason, checked.message);
    if (r.goal_tolerance_m() == 0.0) r.set_goal_tolerance_m(limits.default_tolerance_m);
  } else if (r.goal_tolerance_m() != 0.0) {
    return Reject(proto::REASON_OUT_OF_RANGE, "a goal tolerance without a goal: give --goal X,Y or leave it out");
  }
  return {std::make_unique<ExecutiveBehavior>(r, chosen), proto::REASON_NONE, ""};
}

}  // namespace rover
