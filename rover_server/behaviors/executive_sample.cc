#include "rover_server/behaviors/executive_sample.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/behaviors/segment_behavior.h"
#include "rover_server/manipulation/arm_controller.h"
#include "rover_server/segmentation/sample_segmenter.h"

namespace rover {
namespace {

using Clock = std::chrono::steady_clock;

// The smallest sample the yards scatter (2 cm): a cache without room for one is full.
constexpr double kSmallestSampleM = 0.02;

std::string Fmt(const char* format, double a = 0, double b = 0, double c = 0, double d = 0) {
  char text[240];
  std::snprintf(text, sizeof(text), format, a, b, c, d);
  return text;
}

bool Near(const std::vector<Eigen::Vector2d>& places, const Eigen::Vector2d& p, double radius_m) {
  for (const Eigen::Vector2d& q : places) {
    if ((q - p).norm() <= radius_m) return true;
  }
  return false;
}

Eigen::Vector3d ToWorld(const Pose2& T_world_rover, const Eigen::Vector3d& p_rover) {
  const double c = std::cos(T_world_rover.yaw_rad), s = std::sin(T_world_rover.yaw_rad);
  return {T_world_rover.x_m + c * p_rover.x() - s * p_rover.y(), T_world_rover.y_m + s * p_rover.x() + c * p_rover.y(),
          p_rover.z()};
}

// The arm command that runs `module` on catalogued sample `id`.
proto::Command ModuleCommand(proto::SampleModule module, std::uint32_t id) {
  proto::Command c;
  switch (module) {
    case proto::SAMPLE_MODULE_IMAGE:
      c.mutable_image_sample()->mutable_target()->set_sample_id(id);
      break;
    case proto::SAMPLE_MODULE_ABRADE:
      c.mutable_abrade_sample()->mutable_target()->set_sample_id(id);
      break;
    case proto::SAMPLE_MODULE_DEPLOY:
      c.mutable_deploy_instrument()->mutable_target()->set_sample_id(id);
      break;
    default:
      c.mutable_acquire_sample()->mutable_target()->set_sample_id(id);
      break;
  }
  return c;
}

// A fault of the arm or its hardware ends the run; a routine that only failed at its sample
// (not gripped, strain, unreachable) is a failed attempt and the cycle goes on.
bool EndsTheRun(const Outcome& o) {
  return o.state == proto::ACK_CANCELLED ||
         (o.state == proto::ACK_FAILED && (o.reason == proto::REASON_ARM_FAULT || o.reason == proto::REASON_HARDWARE_FAULT));
}

BehaviorContext Quiet(BehaviorContext& context) {
  BehaviorContext child = context;
  child.report_progress = [](double) {};  // the run's progress is its steps
  return child;
}

// A short goto to approach_distance_m short of the sample, along the line from the rover to it.
Outcome Approach(BehaviorContext& context, const SampleStageContext& stage, const Pose2& from,
                 const Eigen::Vector3d& target_world) {
  const ExecutiveSetup& setup = *stage.setup;
  const Eigen::Vector2d rover(from.x_m, from.y_m), sample(target_world.x(), target_world.y());
  const Eigen::Vector2d along = sample - rover;
  const double distance = along.norm();
  const double stand_off = setup.options.approach_distance_m();
  if (!(distance > stand_off)) {
    return Outcome::Failed(proto::REASON_UNREACHABLE,
                           Fmt("the sample is %.2f m away, inside the approach distance %.2f m, yet out of reach",
                               distance, stand_off));
  }
  const Eigen::Vector2d goal = sample - along / distance * stand_off;
  proto::GoTo go;
  go.set_x_m(goal.x());
  go.set_y_m(goal.y());
  go.set_tolerance_m(0.08);
  go.set_max_steps(setup.options.max_approach_steps());
  NavigationSetup navigation = setup.navigation;
  navigation.observer = stage.on_approach_step;
  BehaviorContext child = Quiet(context);
  return GotoBehavior(go, navigation).Run(child);
}

}  // namespace

bool CacheFull(const ArmServices& arm) {
  return !arm.controller || !arm.controller->cache().CheckRoom(kSmallestSampleM).ok();
}

SampleStageResult RunSampleStage(BehaviorContext& context, const SampleStageContext& stage, SampleMemory* memory,
                                 proto::AutonomyStatus* status) {
  SampleStageResult out;
  const ExecutiveSetup& setup = *stage.setup;
  ArmServices* arm = setup.arm;
  const Clock::time_point start = Clock::now();
  stage.set_stage(proto::EXECUTIVE_STAGE_SEGMENT);
  auto view = context.perception->SegmentLatest();
  if (!view.ok()) {
    out.compute_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    out.seen = "no segmentation: " + view.status().message();
    return out;
  }
  proto::SampleCacheRecord cache;
  double used = 0.0;
  if (arm && arm->controller) {
    cache = arm->controller->cache().record();
    used = arm->controller->cache().fraction_full();
  }
  ExecutiveSegmentedView segmented;
  segmented.step = stage.step;
  segmented.segmentation = view->segmentation;
  segmented.result = ToSegmentResult(*view->segmentation, cache, used, stage.interest, false);
  segmented.result.set_frame_id(view->frame_id);
  segmented.estimate = view->pose;

  // The most interesting located sample not tried before; those below the threshold are left.
  const double exclusion_m = setup.options.retry_exclusion_m();
  const proto::SampleBlob* best = nullptr;
  Eigen::Vector3d best_world = Eigen::Vector3d::Zero();
  for (const proto::SampleBlob& b : segmented.result.blobs()) {
    if (!b.not_located_reason().empty() || !b.located()) continue;
    ++out.blobs;
    const Eigen::Vector3d world =
        ToWorld(view->pose, Eigen::Vector3d(b.p_rover_m().x(), b.p_rover_m().y(), b.p_rover_m().z()));
    const Eigen::Vector2d w2 = world.head<2>();
    out.best_interest = std::max(out.best_interest, b.interest());
    if (!b.interesting()) {
      if (!Near(memory->left, w2, exclusion_m)) {
        memory->left.push_back(w2);
        status->set_left_uninteresting(status->left_uninteresting() + 1);
      }
      continue;
    }
    ++out.interesting;
    if (Near(memory->tried, w2, exclusion_m)) continue;
    if (!best || b.interest() > best->interest()) {
      best = &b;
      best_world = world;
    }
  }
  out.compute_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  if (setup.hooks.on_segmented) setup.hooks.on_segmented(segmented);
  out.seen = Fmt("%.0f sample(s), %.0f interesting (best interest %.2f)", out.blobs, out.interesting, out.best_interest);
  if (!best) {
    out.decided = out.interesting > 0 ? "every interesting sample here was tried already" : "no sample worth a routine";
    return out;
  }
  if (!arm || !arm->controller) {
    out.decided = "an interesting sample, but the rover has no arm";
    return out;
  }

  // Designated like `segment` does, so the routine and the console name it by id.
  proto::CachedSampleRecord details;
  details.set_h(best->h());
  details.set_v(best->v());
  details.set_d(best->d());
  details.set_area_px(best->area_px());
  details.set_volume_m3(best->volume_m3());
  details.set_diameter_m(best->diameter_m());
  if (context.hardware->clock) details.set_found_time_s(context.hardware->clock->NowS());
  const Eigen::Vector3d p_rover(best->p_rover_m().x(), best->p_rover_m().y(), best->p_rover_m().z());
  const std::uint32_t id = arm->catalog.Add(p_rover, best->diameter_m(), view->pose, details);
  const Eigen::Vector2d best2 = best_world.head<2>();
  const double interest = best->interest();
  const std::string what = Fmt("sample %.0f at (%.2f, %.2f) m, interest %.2f", id, best_world.x(), best_world.y(), interest);

  BehaviorOrRejection made = MakeArmBehavior(ModuleCommand(stage.module, id), arm);
  if (!made.behavior) {
    if (made.reason == proto::REASON_UNREACHABLE && !Near(memory->approached, best2, exclusion_m)) {
      // Outside the arm's workspace: approach it, then the next cycle segments again.
      stage.set_stage(proto::EXECUTIVE_STAGE_APPROACH);
      memory->approached.push_back(best2);
      arm->catalog.Remove(id);
      out.decided = what + ": out of the arm's reach, approaching it";
      const Outcome approached = Approach(context, stage, view->pose, best_world);
      out.rover_moved = true;
      if (approached.state == proto::ACK_CANCELLED) {
        out.stop = approached;
        return out;
      }
      if (approached.state == proto::ACK_FAILED && approached.reason != proto::REASON_STEP_LIMIT) {
        memory->tried.push_back(best2);
        status->set_skipped_interesting(status->skipped_interesting() + 1);
        if (approached.reason == proto::REASON_COLLISION || approached.reason == proto::REASON_HARDWARE_FAULT ||
            approached.reason == proto::REASON_NO_ESTIMATE || approached.reason == proto::REASON_NO_TERRAIN_MAP) {
          out.stop = approached;
          out.stop->message = "while approaching " + what + ": " + approached.message;
          return out;
        }
        out.done = "approach failed: " + approached.message;
        return out;
      }
      out.done = "approached: " + approached.message + "; segmenting again";
      return out;
    }
    arm->catalog.Remove(id);
    memory->tried.push_back(best2);
    status->set_skipped_interesting(status->skipped_interesting() + 1);
    out.decided = what + ": left (" + made.message + ")";
    return out;
  }

  stage.set_stage(proto::EXECUTIVE_STAGE_SAMPLE);
  out.decided = what + ": " + SampleModuleName(stage.module);
  status->set_attempts(status->attempts() + 1);
  BehaviorContext child = Quiet(context);
  const Outcome routine = made.behavior->Run(child);
  memory->tried.push_back(best2);
  if (stage.module == proto::SAMPLE_MODULE_DEPLOY) out.rover_moved = true;  // the deployment drives up to it
  ExecutiveSampleAttempt attempt;
  attempt.step = stage.step;
  attempt.module = stage.module;
  attempt.target_world = best_world;
  attempt.interest = interest;
  attempt.success = routine.state == proto::ACK_COMPLETED;
  attempt.reason = routine.reason;
  attempt.message = routine.message;
  if (attempt.success) {
    status->set_successes(status->successes() + 1);
    if (stage.module == proto::SAMPLE_MODULE_ACQUIRE) status->set_acquired(status->acquired() + 1);
    out.done = SampleModuleName(stage.module) + " done: " + routine.message;
  } else {
    arm->catalog.Remove(id);
    out.done = SampleModuleName(stage.module) + " failed: " + routine.message;
  }
  status->set_cache_fill(arm->controller->cache().fraction_full());
  if (setup.hooks.on_attempt) setup.hooks.on_attempt(attempt);
  if (EndsTheRun(routine)) {
    out.stop = routine;
    out.stop->has_arm_result = false;
    out.stop->message = "during the " + SampleModuleName(stage.module) + " routine on " + what + ": " + routine.message;
  }
  return out;
}

}  // namespace rover
