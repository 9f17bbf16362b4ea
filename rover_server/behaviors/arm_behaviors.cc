#include "rover_server/behaviors/arm_behaviors.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <utility>

#include "rover_server/behaviors/command_factory.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/safety_monitor.h"
#include "rover_server/manipulation/manipulation_options.h"

namespace rover {
namespace {

std::string Fmt(const char* format, double a = 0, double b = 0, double c = 0, double d = 0) {
  char text[240];
  std::snprintf(text, sizeof(text), format, a, b, c, d);
  return text;
}

Outcome ToOutcome(const RoutineOutcome& r, const std::string& done) {
  Outcome out;
  const ArmStatus& s = r.status;
  switch (s.kind) {
    case ArmErrorKind::kNone:
      out = Outcome::Completed(done);
      break;
    case ArmErrorKind::kRefused:
      out = Outcome::Failed(proto::REASON_OUT_OF_RANGE, s.message);
      break;
    case ArmErrorKind::kUnreachable:
      out = Outcome::Failed(proto::REASON_UNREACHABLE, s.message);
      break;
    case ArmErrorKind::kNotHomed:
    case ArmErrorKind::kHardware:
      out = Outcome::Failed(proto::REASON_HARDWARE_FAULT, s.message);
      break;
    case ArmErrorKind::kStrain:
      out = Outcome::Failed(proto::REASON_STRAIN_LIMIT, "stopped and lifted clear: " + s.message);
      break;
    case ArmErrorKind::kStopped:
      out = Outcome::Cancelled("arm stopped where it was");
      break;
    case ArmErrorKind::kFailed:
      out = Outcome::Failed(proto::REASON_NOT_ACHIEVED, s.message);
      break;
  }
  out.arm_result = r.result;
  out.has_arm_result = true;
  return out;
}

proto::Reason RejectionReason(ArmErrorKind kind) {
  return kind == ArmErrorKind::kUnreachable ? proto::REASON_UNREACHABLE : proto::REASON_OUT_OF_RANGE;
}

// The arm's encoders against its home sensors before a routine moves it and after it ends
// (safety_monitor.h): an arm fault stops it with the reason, as an event too.
bool ArmSafetyOn(const BehaviorContext& context) { return context.safety && context.safety->enabled(); }

std::optional<Outcome> ArmFault(BehaviorContext& context, const ArmController& arm) {
  if (!ArmSafetyOn(context)) return std::nullopt;
  const SafetyVerdict v = CheckArmEncoders(arm);
  if (v.ok()) return std::nullopt;
  if (context.publisher) context.publisher->PublishEvent(proto::SEVERITY_WARNING_HI, "safety", v.message);
  return Outcome::Failed(v.reason, v.message);
}

// An outcome that ends on an arm fault says so, keeping the routine's result.
Outcome CheckAfter(BehaviorContext& context, const ArmController& arm, Outcome outcome) {
  if (std::optional<Outcome> fault = ArmFault(context, arm)) {
    fault->message += " (the routine " + std::string(outcome.state == proto::ACK_COMPLETED ? "completed" : "ended: ") +
                      (outcome.state == proto::ACK_COMPLETED ? "" : outcome.message) + ")";
    fault->has_arm_result = outcome.has_arm_result;
    fault->arm_result = outcome.arm_result;
    return *fault;
  }
  return outcome;
}

RoutineControl ControlFor(BehaviorContext& context) {
  RoutineControl control;
  control.progress = context.report_progress;
  control.cancelled = context.cancelled;
  RoverStateStore* state = context.state;
  control.odometry = [state](const DriveResult& motion) {
    if (state) state->ApplyOdometry(motion);
  };
  return control;
}

// Where a command's target is now, in the rover frame.
StatusOr<RoutineTarget> Resolve(const proto::ArmTarget& t, ArmServices& arm) {
  RoutineTarget target;
  target.size_m = t.size_m();
  if (!std::isfinite(target.size_m) || target.size_m < 0.0 || target.size_m > 0.5) {
    return Status::Error(Fmt("sample size %g m must be in [0, 0.5] (0: unknown)", t.size_m()));
  }
  switch (t.kind_case()) {
    case proto::ArmTarget::kSampleId: {
      const Pose2 pose = arm.state ? arm.state->Snapshot().T_world_rover : Pose2{};
      const std::optional<Eigen::Vector3d> p = arm.catalog.InRover(t.sample_id(), pose);
      if (!p) return Status::Error("no sample " + std::to_string(t.sample_id()) + " is known (designate it first)");
      target.p_rover_m = *p;
      target.sample_id = t.sample_id();
      if (target.size_m == 0.0) target.size_m = arm.catalog.Find(t.sample_id())->size_m;
      return target;
    }
    case proto::ArmTarget::kPointRoverM:
      target.p_rover_m = {t.point_rover_m().x_m(), t.point_rover_m().y_m(), t.point_rover_m().z_m()};
      return target;
    case proto::ArmTarget::KIND_NOT_SET:
      break;
  }
  return Status::Error("the command names no target: give a sample id or a rover-frame point");
}

class HomeArmBehavior : public Behavior {
 public:
  explicit HomeArmBehavior(ArmServices* arm) : arm_(arm) {}
  std::string Name() const override { return "home_arm"; }
  Outcome Run(BehaviorContext& context) override {
    RoutineControl control = ControlFor(context);
    const ArmStatus s = arm_->controller->Home(control);
    RoutineOutcome r;
    r.status = s;
    r.result.set_routine("home_arm");
    const MicroArmJoints off = arm_->controller->EncoderOffsetsRad();
    return ToOutcome(r, Fmt("homed; encoder offsets %.2f %.2f %.2f %.2f", RadToDeg(off[0]), RadToDeg(off[1]),
                            RadToDeg(off[2]), RadToDeg(off[3])) +
                            Fmt(" %.2f deg; stowed", RadToDeg(off[4])));
  }

 private:
  ArmServices* arm_;
};

class DesignateSampleBehavior : public Behavior {
 public:
  DesignateSampleBehavior(ArmServices* arm, Eigen::Vector3d p, double size) : arm_(arm), p_(p), size_(size) {}
  DesignateSampleBehavior(ArmServices* arm, proto::StereoClick click, double size)
      : arm_(arm), click_(std::move(click)), size_(size) {}
  std::string Name() const override { return "designate_sample"; }
  Outcome Run(BehaviorContext& context) override {
    const Pose2 pose = context.state ? context.state->Snapshot().T_world_rover : Pose2{};
    std::string how = "given";
    if (click_) {
      if (!context.perception) return Outcome::Failed(proto::REASON_HARDWARE_FAULT, "this rover has no calibrated cameras to locate a click with");
      StatusOr<PerceptionService::ClickFix> fix = context.perception->LocateClick(click_->frame_id(), click_->u_px(), click_->v_px(), pose);
      if (!fix.ok()) return Outcome::Failed(proto::REASON_NOT_ACHIEVED, "cannot locate the clicked pixel: " + fix.status().message());
      p_ = fix->p_rover_m;
      how = Fmt("clicked at (%.0f, %.0f) in frame ", click_->u_px(), click_->v_px()) + std::to_string(click_->frame_id()) +
            Fmt(", matched with score %.2f, range sigma %.1f mm", fix->pixel.score, 1000.0 * fix->pixel.range_sigma_m);
    }
    const std::uint32_t id = arm_->catalog.Add(p_, size_, pose);
    Outcome out = Outcome::Completed(Fmt("sample %.0f at (%.3f, %.3f, %.3f) m in the rover frame", id, p_.x(), p_.y(), p_.z()) +
                                     " (" + how + ")");
    out.arm_result.set_routine("designate_sample");
    out.arm_result.set_sample_id(id);
    out.arm_result.mutable_target_rover_m()->set_x_m(p_.x());
    out.arm_result.mutable_target_rover_m()->set_y_m(p_.y());
    out.arm_result.mutable_target_rover_m()->set_z_m(p_.z());
    out.has_arm_result = true;
    return out;
  }

 private:
  ArmServices* arm_;
  Eigen::Vector3d p_ = Eigen::Vector3d::Zero();
  std::optional<proto::StereoClick> click_;
  double size_;
};

enum class Routine { kAcquire, kImage, kAbrade, kDeploy };

const char* RoutineName(Routine r) {
  switch (r) {
    case Routine::kAcquire:
      return "acquire_sample";
    case Routine::kImage:
      return "image_sample";
    case Routine::kAbrade:
      return "abrade_sample";
    case Routine::kDeploy:
      return "deploy_instrument";
  }
  return "arm";
}

ArmStatus Check(Routine r, const ArmController& arm, const RoutineTarget& t) {
  switch (r) {
    case Routine::kAcquire:
      return CheckAcquire(arm, t);
    case Routine::kImage:
      return CheckImage(arm, t);
    case Routine::kAbrade:
      return CheckAbrade(arm, t);
    case Routine::kDeploy:
      return CheckDeploy(arm, t);
  }
  return ArmStatus::Ok();
}

class SampleRoutineBehavior : public Behavior {
 public:
  SampleRoutineBehavior(ArmServices* arm, Routine routine, proto::ArmTarget target)
      : arm_(arm), routine_(routine), target_(std::move(target)) {}
  std::string Name() const override { return RoutineName(routine_); }

  Outcome Run(BehaviorContext& context) override {
    // Resolved again now: a drive queued ahead of this command moved the sample in the rover frame.
    StatusOr<RoutineTarget> target = Resolve(target_, *arm_);
    if (!target.ok()) return Outcome::Failed(proto::REASON_OUT_OF_RANGE, target.status().message());
    ArmController& arm = *arm_->controller;
    if (std::optional<Outcome> fault = ArmFault(context, arm)) return *fault;
    return CheckAfter(context, arm, RunRoutine(context, target));
  }

 private:
  Outcome RunRoutine(BehaviorContext& context, StatusOr<RoutineTarget>& target) {
    RoutineControl control = ControlFor(context);
    ArmController& arm = *arm_->controller;
    switch (routine_) {
      case Routine::kAcquire: {
        const RoutineOutcome r = AcquireAndCache(arm, *target, control);
        if (r.status.ok() && target->sample_id != 0) {
          // The cache's record takes what the rover knew of the sample: signature, area, where
          // and when it was found, its close-up.
          if (std::optional<CatalogedSample> known = arm_->catalog.Find(target->sample_id)) {
            (void)arm.cache().Annotate(target->sample_id, known->details);
          }
          arm_->catalog.Remove(target->sample_id);
        }
        return ToOutcome(r, Fmt("sample cached after %.0f attempt(s); the cache is %.0f%% full; %.0f s", r.result.attempts(),
                                100.0 * r.result.cache_fill_fraction(), r.result.duration_s()));
      }
      case Routine::kImage: {
        const RoutineOutcome r = ImageSample(arm, *target, control);
        if (r.status.ok() && target->sample_id != 0) arm_->catalog.SetCloseUp(target->sample_id, r.result.micro_image_png());
        return ToOutcome(r, Fmt("close-up %.0fx%.0f px, %.1f kB PNG in this acknowledgement; %.0f s", r.micro_image.cols,
                                r.micro_image.rows, r.result.micro_image_png().size() / 1024.0, r.result.duration_s()));
      }
      case Routine::kAbrade: {
        const RoutineOutcome r = AbradeSample(arm, *target, control);
        return ToOutcome(r, Fmt("abraded for %.0f s at %.1f N; %.0f s in all", arm.options().abrade().hold_s(), r.result.force_n(),
                                r.result.duration_s()));
      }
      case Routine::kDeploy: {
        const RoutineOutcome r = DeployInstrument(arm, *target, arm_->tracker, control);
        return ToOutcome(r, Fmt("instrument placed on the sample after %.0f touch-down(s); %.0f s", r.result.attempts(),
                                r.result.duration_s()) +
                                (arm_->tracker ? "" : " (no stereo tracker: the approach was driven open loop)"));
      }
    }
    return Outcome::Failed(proto::REASON_INTERNAL, "unknown routine");
  }

  ArmServices* arm_;
  Routine routine_;
  proto::ArmTarget target_;
};

class TrenchBehavior : public Behavior {
 public:
  TrenchBehavior(ArmServices* arm, TrenchRequest request) : arm_(arm), request_(request) {}
  std::string Name() const override { return "dig_trench"; }
  Outcome Run(BehaviorContext& context) override {
    if (std::optional<Outcome> fault = ArmFault(context, *arm_->controller)) return *fault;
    const RoutineOutcome r = DigTrench(*arm_->controller, request_, ControlFor(context));
    return CheckAfter(context, *arm_->controller, ToOutcome(r, Fmt("%.1f cm deep in %.0f passes, about %.0f cm^3 dug, peak strain %.0f microstrain", r.result.trench_depth_m() * 100,
                            r.result.passes(), r.result.trench_volume_m3() * 1e6, r.result.peak_microstrain()) +
                            Fmt("; %.0f s", r.result.duration_s())));
  }

 private:
  ArmServices* arm_;
  TrenchRequest request_;
};

BehaviorOrRejection Reject(proto::Reason reason, std::string message) { return {nullptr, reason, std::move(message)}; }

}  // namespace

StatusOr<std::unique_ptr<ArmServices>> MakeArmServices(RoverHardware* hw, RoverStateStore* state,
                                                       const proto::ManipulationOptions& overrides) {
  if (!hw || !hw->arm || !hw->strain || !hw->home || !hw->clock) return std::unique_ptr<ArmServices>();
  const proto::ManipulationOptions options = ResolveManipulationOptions(overrides);
  if (Status s = ValidateManipulationOptions(options); !s.ok()) return s;
  ArmDevices devices;
  devices.arm = hw->arm;
  devices.strain = hw->strain;
  devices.home = hw->home;
  devices.tray = hw->tray;
  devices.drive = hw->drive;
  devices.clock = hw->clock;
  auto services = std::make_unique<ArmServices>();
  services->controller = std::make_unique<ArmController>(devices, options);
  if (!options.cache_record_file().empty()) {
    if (Status s = services->controller->cache().AttachFile(options.cache_record_file(), true); !s.ok()) return s;
    // New designations must not reuse the ids of samples already in the restored cache.
    for (std::uint32_t id : services->controller->cache().sample_ids()) services->catalog.ReserveIdsThrough(id);
  }
  services->state = state;
  return services;
}

bool IsArmCommand(const proto::Command& c) {
  switch (c.kind_case()) {
    case proto::Command::kHomeArm:
    case proto::Command::kAcquireSample:
    case proto::Command::kImageSample:
    case proto::Command::kAbradeSample:
    case proto::Command::kDeployInstrument:
    case proto::Command::kDigTrench:
      return true;
    default:
      return false;
  }
}

std::unique_ptr<Behavior> MakeHomeArmBehavior(ArmServices* arm) { return std::make_unique<HomeArmBehavior>(arm); }

BehaviorOrRejection MakeArmBehavior(const proto::Command& command, ArmServices* arm) {
  if (!arm || !arm->controller) return Reject(proto::REASON_HARDWARE_FAULT, "this rover has no MicroArm-I");
  const ArmController& controller = *arm->controller;
  auto routine = [&](Routine r, const proto::ArmTarget& t) -> BehaviorOrRejection {
    StatusOr<RoutineTarget> target = Resolve(t, *arm);
    if (!target.ok()) return Reject(proto::REASON_OUT_OF_RANGE, target.status().message());
    if (ArmStatus s = Check(r, controller, *target); !s.ok()) return Reject(RejectionReason(s.kind), s.message);
    return {std::make_unique<SampleRoutineBehavior>(arm, r, t), proto::REASON_NONE, ""};
  };
  switch (command.kind_case()) {
    case proto::Command::kHomeArm:
      return {MakeHomeArmBehavior(arm), proto::REASON_NONE, ""};
    case proto::Command::kDesignateSample: {
      const auto& d = command.designate_sample();
      if (!std::isfinite(d.size_m()) || d.size_m() < 0.0 || d.size_m() > 0.5) {
        return Reject(proto::REASON_OUT_OF_RANGE, "the sample's size must be in [0, 0.5] m (0: unknown)");
      }
      if (d.has_left_click()) {
        const auto& c = d.left_click();
        if (!std::isfinite(c.u_px()) || !std::isfinite(c.v_px()) || c.u_px() < 0.0 || c.v_px() < 0.0 || c.u_px() > 1e5 ||
            c.v_px() > 1e5) {
          return Reject(proto::REASON_OUT_OF_RANGE, "the clicked pixel must be finite, non-negative and inside an image");
        }
        return {std::make_unique<DesignateSampleBehavior>(arm, c, d.size_m()), proto::REASON_NONE, ""};
      }
      const Eigen::Vector3d p(d.point_rover_m().x_m(), d.point_rover_m().y_m(), d.point_rover_m().z_m());
      if (!p.allFinite() || p.norm() > 10.0) return Reject(proto::REASON_OUT_OF_RANGE, "the sample's point must be finite and within 10 m");
      return {std::make_unique<DesignateSampleBehavior>(arm, p, d.size_m()), proto::REASON_NONE, ""};
    }
    case proto::Command::kAcquireSample:
      return routine(Routine::kAcquire, command.acquire_sample().target());
    case proto::Command::kImageSample:
      return routine(Routine::kImage, command.image_sample().target());
    case proto::Command::kAbradeSample:
      return routine(Routine::kAbrade, command.abrade_sample().target());
    case proto::Command::kDeployInstrument:
      return routine(Routine::kDeploy, command.deploy_instrument().target());
    case proto::Command::kDigTrench: {
      const auto& t = command.dig_trench();
      TrenchRequest r{t.x_m(), t.y_m(), t.length_m(), t.depth_m(), controller.options().trench().adaptive()};
      if (ArmStatus s = CheckTrench(controller, r); !s.ok()) return Reject(RejectionReason(s.kind), s.message);
      return {std::make_unique<TrenchBehavior>(arm, r), proto::REASON_NONE, ""};
    }
    default:
      return Reject(proto::REASON_UNKNOWN_COMMAND, "command '" + CommandName(command) + "' is not an arm command");
  }
}

}  // namespace rover
