#include "rover_server/behaviors/executive.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>

#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/command_executor.h"
#include "rover_server/behaviors/executive_sample.h"
#include "rover_server/behaviors/navigation_step.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/safety_monitor.h"
#include "rover_server/manipulation/arm_controller.h"
#include "rover_server/planning/flow_navigator.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/planning/reactive_avoider.h"

namespace rover {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::string Fmt(const char* format, double a = 0, double b = 0, double c = 0) {
  char text[240];
  std::snprintf(text, sizeof(text), format, a, b, c);
  return text;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t k = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

bool FiniteState(const RoverStateSnapshot& s) { return s.T_world_rover.IsFinite() && s.covariance.allFinite(); }

}  // namespace

// One run of the cycle: the planners, the safety monitor and the status it keeps.
class ExecutiveBehavior::Cycle {
 public:
  Cycle(ExecutiveBehavior* owner, BehaviorContext& context)
      : setup_(owner->setup_), request_(owner->request_), status_(owner->status_), context_(context) {}

  Outcome Run();

 private:
  void SetStage(proto::ExecutiveStage stage) {
    status_.set_stage(stage);
    Publish();
  }
  void Publish() {
    if (setup_.board) setup_.board->Set(status_);
  }
  // Ends the run: the end cause and the outcome the final ack carries.
  Outcome End(proto::AutonomyEndCause cause, Outcome outcome) {
    status_.set_running(false);
    status_.set_stage(proto::EXECUTIVE_STAGE_STOPPED);
    status_.set_end_cause(cause);
    status_.set_end_reason(cause == proto::AUTONOMY_END_FAULT ? static_cast<int>(outcome.reason) : 0);
    status_.set_end_message(outcome.message);
    status_.set_cycle_ms_median(Median(cycle_ms_));
    if (setup_.arm && setup_.arm->controller) status_.set_cache_fill(setup_.arm->controller->cache().fraction_full());
    Publish();
    if (cause == proto::AUTONOMY_END_FAULT && context_.publisher) {
      context_.publisher->PublishEvent(proto::SEVERITY_WARNING_HI, "executive",
                                       "autonomy stopped at step " + std::to_string(status_.step()) + ": " + outcome.message);
    }
    outcome.has_navigation_result = true;
    outcome.navigation_result = result_;
    outcome.has_autonomy_status = true;
    outcome.autonomy_status = status_;
    return outcome;
  }
  Outcome Fault(const Outcome& failure) {
    return End(proto::AUTONOMY_END_FAULT, Outcome::Failed(failure.reason, failure.message));
  }
  Outcome Stopped(std::uint32_t step) {
    const std::string why = context_.cancel_reason ? context_.cancel_reason() : "";
    const bool link_lost = why.rfind(CommandExecutor::kLinkLostPrefix, 0) == 0;
    return End(link_lost ? proto::AUTONOMY_END_LINK_LOST : proto::AUTONOMY_END_OPERATOR_STOP,
               Outcome::Cancelled("stopped at step " + std::to_string(step)));
  }
  double NowS() const {
    if (context_.hardware->clock) return context_.hardware->clock->NowS();
    return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
  }
  void Log(proto::ExecutiveStepRecord record) {
    if (setup_.hooks.on_step) setup_.hooks.on_step(record);
    *status_.add_recent_steps() = std::move(record);
    const int keep = static_cast<int>(std::max<std::uint32_t>(1, setup_.options.log_length()));
    if (status_.recent_steps_size() > keep) {
      status_.mutable_recent_steps()->DeleteSubrange(0, status_.recent_steps_size() - keep);
    }
    Publish();
  }
  void CountDriveStep(const NavigationStepRecord& record) {
    if (record.collided) status_.set_collisions(status_.collisions() + 1);
    if (setup_.hooks.on_drive_step) setup_.hooks.on_drive_step(record);
  }
  // Stop conditions checked before each cycle: the time and the cache.
  std::optional<Outcome> StopCondition(double start_s);
  StepDecision Decide(const LookOutcome& look, const RoverStateSnapshot& s, NavigationStepRecord* record);
  // A stuck or slipping step: back off and try another heading, or give up with the reason.
  std::optional<Outcome> Recover(const SafetyVerdict& verdict, bool turn);
  // The drive step `decision` asks for (or a step back when a rock is inside the turning circle),
  // checked by the monitor before and after; logs the cycle. An outcome when the run ends.
  std::optional<Outcome> DriveOneStep(std::uint32_t step, const StepDecision& decision, const RoverStateSnapshot& s,
                                      double compute_ms, NavigationStepRecord* record, proto::ExecutiveStepRecord* log);

  ExecutiveSetup& setup_;
  const proto::AutonomyStart& request_;
  proto::AutonomyStatus& status_;
  BehaviorContext& context_;
  proto::NavigationResult result_;
  std::vector<double> cycle_ms_;
  std::optional<SafetyMonitor> monitor_;
  std::optional<ReactiveAvoider> avoider_;
  std::optional<FlowNavigator> navigator_;
  std::optional<MapObstacleFinder> finder_;
  std::optional<SafetyStep> last_step_;  // the monitored motion since the previous look
  bool last_forward_ = false;            // the last drive step went forward
};

std::optional<Outcome> ExecutiveBehavior::Cycle::StopCondition(double start_s) {
  if (request_.max_duration_s() > 0.0 && NowS() - start_s >= request_.max_duration_s()) {
    return End(proto::AUTONOMY_END_TIME_UP,
               Outcome::Completed(Fmt("time up after %.0f s and %.0f step(s)", NowS() - start_s, status_.step())));
  }
  if (request_.module() == proto::SAMPLE_MODULE_ACQUIRE && setup_.arm && CacheFull(*setup_.arm)) {
    return End(proto::AUTONOMY_END_CACHE_FULL,
               Outcome::Completed(Fmt("the cache is full (%.0f%%) after %.0f step(s)",
                                      100.0 * setup_.arm->controller->cache().fraction_full(), status_.step())));
  }
  return std::nullopt;
}

StepDecision ExecutiveBehavior::Cycle::Decide(const LookOutcome& look, const RoverStateSnapshot& s,
                                              NavigationStepRecord* record) {
  const Clock::time_point start = Clock::now();
  StepDecision decision;
  if (navigator_) {
    const std::vector<Obstacle> obstacles =
        StepObstacles(setup_.navigation, *context_.perception, *finder_, look.points_rover_m, s.T_world_rover);
    navigator_->SetObstacles(obstacles);
    record->obstacles = obstacles.size();
    decision = navigator_->CheckGoal().ok() ? navigator_->Decide(s.T_world_rover, s.covariance)
                                            : StepDecision::Stop(navigator_->CheckGoal().message(), true);
  } else {
    TerrainView view;
    view.points_rover_m = look.points_rover_m;
    const NavigationRoutineLimits& limits = setup_.navigation.limits;
    AddYardFence(setup_.navigation.services->yard(), s.T_world_rover, limits.yard_fence_inset_m,
                 limits.yard_fence_height_m, setup_.navigation.planning.reactive().lookahead_m() + 1.0,
                 &view.points_rover_m);
    decision = avoider_->Decide(view);
  }
  record->decide_ms = MsSince(start);
  record->decision = decision;
  return decision;
}

std::optional<Outcome> ExecutiveBehavior::Cycle::Recover(const SafetyVerdict& verdict, bool turn) {
  SetStage(proto::EXECUTIVE_STAGE_RECOVER);
  monitor_->Report(verdict);
  const SafetyVerdict r = monitor_->Recover(turn, verdict.message);
  if (r.ok()) return std::nullopt;
  monitor_->Report(r);
  if (r.reason == proto::REASON_STOPPED) return Stopped(status_.step());
  return Fault(Outcome::Failed(r.reason, r.message));
}

std::optional<Outcome> ExecutiveBehavior::Cycle::DriveOneStep(std::uint32_t step, const StepDecision& decision,
                                                               const RoverStateSnapshot& s, double compute_ms,
                                                               NavigationStepRecord* record,
                                                               proto::ExecutiveStepRecord* log) {
  const bool forward = decision.action == StepDecision::Action::kForward;
  DriveInterface* drive = context_.hardware->drive;
  const proto::PlanningOptions& planning = setup_.navigation.planning;
  const bool back_up = !forward && !request_.has_goal() && last_forward_ &&
                       setup_.navigation.limits.back_up_before_blocked_turns &&
                       RockInsideTurn(*context_.perception, *finder_, s.T_world_rover, RoverRadiusM(planning.rover()));
  SafetyStep safety_step;
  if (back_up) {
    const double d = planning.reactive().step_m();
    safety_step = {false, -d, d / drive->NominalSpeedMPerS()};
  } else if (forward) {
    safety_step = {false, decision.distance_m, decision.distance_m / drive->NominalSpeedMPerS()};
  } else {
    safety_step = {true, decision.turn_rad, std::abs(decision.turn_rad) / drive->NominalTurnRateRadPerS()};
  }
  if (monitor_) {
    if (const SafetyVerdict v = monitor_->BeforeStep(safety_step); !v.ok()) {
      monitor_->Report(v);
      return Fault(Outcome::Failed(v.reason, v.message));
    }
  }
  cycle_ms_.push_back(compute_ms);
  log->set_compute_ms(compute_ms);
  SetStage(proto::EXECUTIVE_STAGE_DRIVE);
  StepResult driven;
  if (back_up) {
    driven.drive = drive->Backward(safety_step.duration_s);
    context_.state->ApplyOdometry(driven.drive);
    log->set_decided(log->decided() + "; backing up instead: a rock inside the turning circle");
  } else {
    driven = DriveStep(context_, decision);
  }
  last_forward_ = forward && !back_up;
  if (forward) {
    result_.set_forwards(result_.forwards() + 1);
  } else if (!back_up) {
    result_.set_turns(result_.turns() + 1);
  }
  RecordStep(context_, step, driven, [this](const NavigationStepRecord& r) { CountDriveStep(r); }, &result_, record);
  *log->mutable_pose() = result_.track(result_.track_size() - 1);
  const std::string moved = back_up ? "backed up" : forward ? Fmt("forward %.2f m", decision.distance_m)
                                                            : Fmt("turned %.0f deg", RadToDeg(decision.turn_rad));
  log->set_done(log->done().empty() ? moved : log->done() + "; " + moved);
  if (auto failure = DriveFailure(driven, step)) {
    Log(*log);
    if (failure->state == proto::ACK_CANCELLED) return Stopped(step);
    return Fault(*failure);
  }
  if (!FiniteState(context_.state->Snapshot())) return Fault(NoEstimate());
  if (monitor_) {
    const SafetyVerdict v = monitor_->CheckDrive(safety_step, driven.drive);
    if (v.action == SafetyVerdict::Action::kRecover) {
      log->set_seen(log->seen() + "; " + v.message);
      log->set_done(log->done() + "; backing off to try another heading");
      Log(*log);
      if (auto end = Recover(v, safety_step.turn)) return *end;
      last_forward_ = false;
      return std::nullopt;
    }
    if (v.action == SafetyVerdict::Action::kStop) {
      monitor_->Report(v);
      Log(*log);
      return Fault(Outcome::Failed(v.reason, v.message));
    }
    last_step_ = safety_step;
  }
  Log(*log);
  return std::nullopt;
}

Outcome ExecutiveBehavior::Cycle::Run() {
  status_.Clear();
  status_.set_running(true);
  *status_.mutable_request() = request_;
  result_.set_routine("autonomy");
  const bool goal_mode = request_.has_goal();
  if (!context_.perception) {
    return Fault(Outcome::Failed(proto::REASON_HARDWARE_FAULT, "no calibrated stereo cameras: the executive needs to see"));
  }
  if (!FiniteState(context_.state->Snapshot())) return Fault(NoEstimate());
  const proto::PlanningOptions& planning = setup_.navigation.planning;
  auto finder = MapObstacleFinder::Create(planning.map_obstacles(), planning.rover());
  if (!finder.ok()) return Fault(Outcome::Failed(proto::REASON_INTERNAL, "planner options: " + finder.status().message()));
  finder_.emplace(std::move(finder).value());
  if (goal_mode) {
    auto navigator = FlowNavigator::Create(planning.flow(), planning.rover());
    if (!navigator.ok()) return Fault(Outcome::Failed(proto::REASON_INTERNAL, "planner options: " + navigator.status().message()));
    navigator_.emplace(std::move(navigator).value());
    navigator_->SetYard(ToYard(setup_.navigation.services->yard()));
    navigator_->SetGoal({request_.goal().x_m(), request_.goal().y_m()}, request_.goal_tolerance_m());
    navigator_->ResetHistory();
    *result_.mutable_goal() = request_.goal();
    result_.set_tolerance_m(request_.goal_tolerance_m());
  } else {
    auto avoider = ReactiveAvoider::Create(planning.reactive(), planning.rover());
    if (!avoider.ok()) return Fault(Outcome::Failed(proto::REASON_INTERNAL, "planner options: " + avoider.status().message()));
    avoider_.emplace(std::move(avoider).value());
    avoider_->Reset();
  }
  if (context_.safety && context_.safety->enabled()) {
    monitor_.emplace(*context_.safety, &context_, /*autonomous=*/true);
    monitor_->set_dead_reckon_when_featureless(setup_.options.dead_reckon_when_featureless());
  }

  const bool sampling = request_.module() != proto::SAMPLE_MODULE_OFF && setup_.arm && setup_.arm->controller;
  SampleStageContext sample_stage;
  sample_stage.setup = &setup_;
  sample_stage.module = request_.module();
  sample_stage.interest = context_.perception->interest_options();
  sample_stage.interest.set_threshold(request_.interest_threshold());
  sample_stage.interest.set_beta(request_.beta());
  sample_stage.set_stage = [this](proto::ExecutiveStage stage) { SetStage(stage); };
  sample_stage.on_approach_step = [this](const NavigationStepRecord& r) { CountDriveStep(r); };
  SampleMemory memory;

  *result_.add_track() = MakeTrackPoint(context_.state->Snapshot().T_world_rover, TruePose(context_));
  const double start_s = NowS();
  const std::uint32_t max_steps = request_.max_steps();
  std::uint32_t empty_maps = 0;
  context_.report_progress(0.0);
  Publish();

  for (std::uint32_t step = 0; step < max_steps; ++step) {
    status_.set_step(step);
    if (context_.cancelled()) return Stopped(step);
    if (auto stop = StopCondition(start_s)) return *stop;
    proto::ExecutiveStepRecord log;
    log.set_step(step);
    NavigationStepRecord record;
    record.index = step;

    // Look: stereo pair -> terrain map -> registration -> EKF.
    SetStage(proto::EXECUTIVE_STAGE_LOOK);
    StatusOr<PerceptionService::LookResult> looked =
        context_.perception->Look(*context_.hardware, *context_.state, context_.publisher);
    if (monitor_) {
      const SafetyVerdict v = monitor_->CheckLook(last_step_ ? &*last_step_ : nullptr, looked);
      if (v.action == SafetyVerdict::Action::kStop) {
        monitor_->Report(v);
        return Fault(Outcome::Failed(v.reason, v.message));
      }
      if (v.action == SafetyVerdict::Action::kRecover) {
        if (auto end = Recover(v, last_step_ && last_step_->turn)) return *end;
        last_step_.reset();
        log.set_seen("the last step did not move the rover as commanded: " + v.message);
        log.set_done("backed off and turned to another heading");
        Log(log);
        continue;
      }
    }
    last_step_.reset();
    LookOutcome look = ExamineLook(looked, &empty_maps, setup_.navigation.limits);
    if (look.failure) return Fault(*look.failure);
    SetStage(proto::EXECUTIVE_STAGE_LOCALIZE);
    log.set_terrain_points(static_cast<std::uint32_t>(look.points_rover_m.size()));
    log.set_registration_accepted(looked->registration.accepted);
    record.look_ms = look.ms;
    record.terrain_points = look.points_rover_m.size();
    record.textured = look.textured;
    double compute_ms = look.ms;
    if (!FiniteState(context_.state->Snapshot())) return Fault(NoEstimate());
    if (setup_.arm && setup_.arm->controller && context_.safety && context_.safety->enabled()) {
      if (const SafetyVerdict v = CheckArmEncoders(*setup_.arm->controller); !v.ok()) {
        if (context_.publisher) context_.publisher->PublishEvent(proto::SEVERITY_WARNING_HI, "safety", v.message);
        return Fault(Outcome::Failed(v.reason, v.message));
      }
    }
    log.set_seen(Fmt("%.0f terrain-map points, registration ", look.points_rover_m.size()) +
                 (looked->registration.accepted ? "accepted" : "refused"));

    // Segmentation -> interest -> the sample module.
    if (sampling) {
      sample_stage.step = step;
      SampleStageResult sampled = RunSampleStage(context_, sample_stage, &memory, &status_);
      compute_ms += sampled.compute_ms;
      log.set_blobs(sampled.blobs);
      log.set_interesting(sampled.interesting);
      log.set_best_interest(sampled.best_interest);
      log.set_seen(log.seen() + "; " + sampled.seen);
      log.set_decided(sampled.decided);
      log.set_done(sampled.done);
      if (sampled.stop) {
        if (sampled.stop->state == proto::ACK_CANCELLED) return Stopped(step);
        if (context_.publisher && sampled.stop->reason != proto::REASON_ARM_FAULT) {
          context_.publisher->PublishEvent(proto::SEVERITY_WARNING_HI, "safety", sampled.stop->message);
        }
        return Fault(*sampled.stop);
      }
      if (sampled.rover_moved) {
        // The map this cycle began with is stale now: the next cycle looks from where the rover is.
        if (!FiniteState(context_.state->Snapshot())) return Fault(NoEstimate());
        log.set_compute_ms(compute_ms);
        cycle_ms_.push_back(compute_ms);
        *log.mutable_pose() = MakeTrackPoint(context_.state->Snapshot().T_world_rover, TruePose(context_));
        *result_.add_track() = log.pose();
        Log(log);
        last_forward_ = false;
        continue;
      }
      if (context_.cancelled()) return Stopped(step);
    }

    // Reactive avoidance or the potential-flow planner.
    SetStage(proto::EXECUTIVE_STAGE_PLAN);
    const RoverStateSnapshot s = context_.state->Snapshot();
    if (!FiniteState(s)) return Fault(NoEstimate());
    record.estimate_before = s.T_world_rover;
    const StepDecision decision = Decide(look, s, &record);
    compute_ms += record.decide_ms;
    result_.set_last_decision(decision.why);
    const std::string decided = std::string(ActionName(decision.action)) + ": " + decision.why;
    log.set_decided(log.decided().empty() ? decided : log.decided() + "; " + decided);
    if (decision.action == StepDecision::Action::kArrived) {
      result_.set_steps(step);
      return End(proto::AUTONOMY_END_GOAL_REACHED, Outcome::Completed("goal reached at step " + std::to_string(step) +
                                                                     ": " + decision.why));
    }
    if (decision.action == StepDecision::Action::kStop) {
      return Fault(Outcome::Failed(decision.refusal && goal_mode ? proto::REASON_GOAL_IN_OBSTACLE : proto::REASON_BLOCKED,
                                   "the planner stopped the rover: " + decision.why));
    }

    // One drive step, checked by the safety monitor before (estimate, hazard ahead) and after.
    if (auto end = DriveOneStep(step, decision, s, compute_ms, &record, &log)) return *end;
    context_.report_progress(static_cast<double>(step + 1) / max_steps);
  }
  status_.set_step(max_steps);
  return End(proto::AUTONOMY_END_STEPS_DONE,
             Outcome::Completed(Fmt("%.0f steps, %.2f m; ", max_steps, result_.distance_m()) +
                                Fmt("%.0f sample routine(s), %.0f succeeded", status_.attempts(), status_.successes())));
}

ExecutiveBehavior::ExecutiveBehavior(proto::AutonomyStart request, ExecutiveSetup setup)
    : request_(std::move(request)), setup_(std::move(setup)) {
  *status_.mutable_request() = request_;
}

Outcome ExecutiveBehavior::Run(BehaviorContext& context) {
  struct ClearRoutine {
    NavigationServices* services;
    ~ClearRoutine() {
      if (services) services->ClearRoutine();
    }
  } guard{setup_.navigation.services};
  Cycle cycle(this, context);
  return cycle.Run();
}

}  // namespace rover
