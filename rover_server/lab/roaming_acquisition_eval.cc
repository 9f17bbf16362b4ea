#include "rover_server/lab/roaming_acquisition_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>

#include "common/options/options_loader.h"
#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/executive.h"
#include "rover_server/behaviors/navigation_behaviors.h"
#include "rover_server/behaviors/safety_options.h"
#include "rover_server/lab/localization_plots.h"
#include "rover_server/lab/roaming_acquisition_plot.h"
#include "rover_server/segmentation/sample_segmenter.h"
#include "rover_server/sim/stereo_renderer.h"

namespace rover {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// What every way of running the cycle shares: the truth track, collisions, the grading of each
// segmented view at its capture.
class RunRecorder {
 public:
  RunRecorder(Loop& loop, const RoamingAcquisitionOptions& options, RoamingAcquisitionRun* run)
      : loop_(loop), options_(options), run_(run),
        segmentation_(loop.perception->options().segmentation()),
        wheels_(WheelPoints(options.base.config.planning().rover())) {
    run_->truth.push_back(*loop.drive->TruePose());
    run_->estimate.push_back(loop.state->Snapshot().T_world_rover);
    collisions_before_ = loop.drive->stats().collisions;
  }

  // A segmentation of the latest capture, before the rover moves or picks anything up: graded
  // against the truth behind that capture.
  void Segmented(std::uint32_t step, const Segmentation& seg) {
    const std::optional<StereoRender> render = loop_.rover->stereo().LastRender();
    if (!render) return;
    const GradedView view = GradeSegmentedView(loop_.rover->world(), *render, seg, segmentation_, options_.grading);
    SegmentationEvalResult& t = run_->table_4_2;
    t.Count(view.graded.grade);
    t.images_with_sample += view.samples_in_workspace > 0;
    t.centroid_errors_m.insert(t.centroid_errors_m.end(), view.graded.errors_m.begin(), view.graded.errors_m.end());
    seg_times_ms_.push_back(seg.time_ms);
    SegmentationEvalImage row;
    row.index = static_cast<int>(step);
    row.grade = view.graded.grade;
    row.samples_in_workspace = view.samples_in_workspace;
    row.samples_found = view.samples_found;
    row.time_ms = seg.time_ms;
    row.why = view.graded.why;
    if (!options_.out_dir.empty() && row.grade != SegmentationGrade::kCorrectSample &&
        row.grade != SegmentationGrade::kCorrectNoSample) {
      char name[96];
      std::snprintf(name, sizeof(name), "seg_step%03u_%s.png", step, SegmentationGradeName(row.grade));
      WriteGradedOverlay(*render, seg, view, (std::filesystem::path(options_.out_dir) / name).string());
    }
    last_grade_ = row.grade;
    t.per_image.push_back(std::move(row));
  }

  // After each drive step (the cycle's, or an approach's).
  void Moved(const Pose2& estimate_after) {
    const Pose2 now = *loop_.drive->TruePose();
    run_->distance_m += std::hypot(now.x_m - run_->truth.back().x_m, now.y_m - run_->truth.back().y_m);
    run_->truth.push_back(now);
    run_->estimate.push_back(estimate_after);
    if (WheelInPit(loop_.rover->world(), now, wheels_)) ++pit_entries_;
    const Pose2& anchor = run_->truth[window_start_];
    const int last = static_cast<int>(run_->truth.size()) - 1;
    if (std::hypot(now.x_m - anchor.x_m, now.y_m - anchor.y_m) > kLockRadiusM) {
      window_start_ = last;
    } else if (last - window_start_ >= kLockWindowSteps) {
      ++run_->oscillation_locks;
      window_start_ = last;
    }
  }

  // After each cycle: its compute time and a line for the log.
  void Cycled(double cycle_ms, const std::string& line) {
    const Pose2 now = *loop_.drive->TruePose();
    cycle_ms_.push_back(cycle_ms);
    char text[256];
    std::snprintf(text, sizeof(text), "%3zu truth %.2f,%.2f,%.0f est %.2f,%.2f  %-17s %6.1f ms  ", cycle_ms_.size(),
                  now.x_m, now.y_m, RadToDeg(now.yaw_rad), run_->estimate.back().x_m, run_->estimate.back().y_m,
                  last_grade_ ? SegmentationGradeName(*last_grade_) : "-", cycle_ms);
    run_->step_log.push_back(text + line);
    if (options_.base.verbose) std::fprintf(stderr, "%s\n", run_->step_log.back().c_str());
    last_grade_.reset();
  }

  void Finish() {
    for (std::size_t i = 0; i < run_->truth.size() && i < run_->estimate.size(); ++i) {
      const double e = std::hypot(run_->truth[i].x_m - run_->estimate[i].x_m, run_->truth[i].y_m - run_->estimate[i].y_m);
      run_->estimate_max_m = std::max(run_->estimate_max_m, e);
      run_->estimate_final_m = e;
    }
    run_->collisions = loop_.drive->stats().collisions - collisions_before_ + pit_entries_;
    run_->cycle_ms_median = Median(cycle_ms_);
    std::vector<double> errors = run_->table_4_2.centroid_errors_m;
    run_->table_4_2.centroid_error_median_m = errors.empty() ? std::nan("") : Median(errors);
    run_->table_4_2.median_time_ms = Median(seg_times_ms_);
  }

 private:
  Loop& loop_;
  const RoamingAcquisitionOptions& options_;
  RoamingAcquisitionRun* run_;
  proto::SegmentationOptions segmentation_;
  std::vector<Eigen::Vector2d> wheels_;
  static constexpr int kLockWindowSteps = 36;
  static constexpr double kLockRadiusM = 0.15;
  int collisions_before_ = 0, pit_entries_ = 0, window_start_ = 0;
  std::vector<double> cycle_ms_, seg_times_ms_;
  std::optional<SegmentationGrade> last_grade_;
};

// With the executive: section 4.6's cycle itself (ExecutiveBehavior with the acquisition module),
// the rover's own arm services and cache, the safety monitor as the server configures it.
Status RunExecutive(Loop& loop, const RoamingAcquisitionOptions& options, RoamingAcquisitionRun* run) {
  RunRecorder recorder(loop, options, run);
  const proto::RoverConfig& config = options.base.config;
  auto arm = MakeArmServices(&loop.rover->hardware(), loop.state.get(), config.manipulation());
  if (!arm.ok()) return arm.status();
  if (!arm.value()) return Status::Error("the simulated rover has no arm");
  ExecutiveSetup setup;
  setup.navigation.planning = config.planning();
  setup.navigation.services = loop.services.get();
  setup.arm = arm.value().get();
  setup.options = ResolveExecutiveOptions(config.executive());
  setup.hooks.on_segmented = [&](const ExecutiveSegmentedView& view) {
    if (view.segmentation) recorder.Segmented(view.step, *view.segmentation);
  };
  setup.hooks.on_attempt = [&](const ExecutiveSampleAttempt& a) {
    AcquisitionAttempt& out = run->attempt_log.emplace_back();
    out.step = a.step;
    out.target_world = a.target_world;
    // Through the rover frame: from the estimate the rover placed it with, to the truth.
    const Pose2& est = run->estimate.back();
    const Pose2& truth = run->truth.back();
    const Eigen::Vector2d d = a.target_world.head<2>() - Eigen::Vector2d(est.x_m, est.y_m);
    const double back = truth.yaw_rad - est.yaw_rad;
    out.target_true_xy = Eigen::Vector2d(truth.x_m, truth.y_m) +
                         Eigen::Vector2d(std::cos(back) * d.x() - std::sin(back) * d.y(),
                                         std::sin(back) * d.x() + std::cos(back) * d.y());
    out.interest = a.interest;
    out.success = a.success;
    out.reason = a.success ? "" : proto::Reason_Name(a.reason);
    out.message = a.message;
  };
  // Every drive step, the cycle's and an approach's: the truth track.
  setup.hooks.on_drive_step = [&](const NavigationStepRecord& r) { recorder.Moved(r.estimate_after); };
  setup.hooks.on_step = [&](const proto::ExecutiveStepRecord& r) {
    recorder.Cycled(r.compute_ms(), r.seen() + " | " + r.decided() + " | " + r.done());
  };
  proto::Command command;
  proto::AutonomyStart* start = command.mutable_autonomy_start();
  start->set_max_steps(options.steps);
  start->set_module(proto::SAMPLE_MODULE_ACQUIRE);
  BehaviorOrRejection made = MakeExecutiveBehavior(command, setup, loop.perception->interest_options());
  if (!made.behavior) return Status::Error("autonomy_start rejected: " + made.message);
  const proto::SafetyOptions safety = config.has_safety() ? config.safety() : DefaultSafetyOptions();
  loop.context.safety = &safety;
  const Outcome outcome = made.behavior->Run(loop.context);
  loop.context.safety = nullptr;
  recorder.Finish();
  if (!outcome.has_autonomy_status) return Status::Error("the executive's final ack carries no status: " + outcome.message);
  const proto::AutonomyStatus& status = outcome.autonomy_status;
  run->steps = static_cast<int>(status.step());
  run->acquired = static_cast<int>(status.acquired());
  run->attempts = static_cast<int>(status.attempts());
  run->successes = static_cast<int>(status.successes());
  run->skipped_interesting = static_cast<int>(status.skipped_interesting());
  run->left_uninteresting = static_cast<int>(status.left_uninteresting());
  run->cache_fill = status.cache_fill();
  run->faults = status.end_cause() == proto::AUTONOMY_END_FAULT ? 1 : 0;
  run->end = proto::AutonomyEndCause_Name(status.end_cause());
  run->end_message = status.end_message();
  if (status.end_cause() == proto::AUTONOMY_END_FAULT) {
    run->end_message += " (" + proto::Reason_Name(static_cast<proto::Reason>(status.end_reason())) + ")";
  }
  proto::InterestOptions interest = loop.perception->interest_options();
  if (status.request().interest_threshold() > 0.0) interest.set_threshold(status.request().interest_threshold());
  if (status.request().beta() > 0.0) interest.set_beta(status.request().beta());
  run->cache = CheckCacheSignatures(arm.value()->controller->cache().record(), interest);
  run->acquired_true = static_cast<int>(loop.rover->arm().cache().sample_ids().size());
  return Status::Ok();
}

void WriteRunFiles(const Loop& loop, const RoamingAcquisitionRun& run, const std::string& out_dir) {
  const std::filesystem::path out(out_dir);
  std::vector<double> stamps;
  for (std::size_t i = 0; i < run.truth.size(); ++i) stamps.push_back(static_cast<double>(i));
  (void)WriteTumTrajectory((out / "truth.tum").string(), stamps, run.truth);
  (void)WriteTumTrajectory((out / "estimate.tum").string(), stamps, run.estimate);
  std::ofstream log(out / "steps.log");
  for (const std::string& line : run.step_log) log << line << "\n";
  for (const AcquisitionAttempt& a : run.attempt_log) {
    log << "attempt at step " << a.step << ": " << (a.success ? "acquired" : "failed " + a.reason) << " (interest "
        << a.interest << ") " << a.message << "\n";
  }
  char title[160];
  std::snprintf(title, sizeof(title), "sample field, seed %llu: %d steps, %d acquired of %d attempts",
                static_cast<unsigned long long>(run.seed), run.steps, run.acquired, run.attempts);
  if (Status s = WriteAcquisitionPlot(loop.rover->sky(), loop.rover->world(), run, title, (out / "track.png").string());
      !s.ok()) {
    std::fprintf(stderr, "plot: %s\n", s.message().c_str());
  }
}

}  // namespace

StatusOr<proto::World> MakeSampleFieldYard(const std::string& deploy_dir, std::uint64_t seed) {
  proto::World world;
  const std::string path = (std::filesystem::path(deploy_dir) / "worlds" / "sample_field.textproto").string();
  if (Status s = MergeTextProtoFile(path, &world); !s.ok()) return s;
  world.set_name("sample_field_" + std::to_string(seed));
  if (world.has_random()) world.mutable_random()->set_seed(world.random().seed() + 7919 * seed);
  // The same yard design under another sun and another first heading each seed.
  world.mutable_sun()->set_azimuth_deg(std::fmod(world.sun().azimuth_deg() + 97.0 * static_cast<double>(seed), 360.0));
  world.mutable_sun()->set_elevation_deg(35.0 + std::fmod(13.0 * static_cast<double>(seed), 30.0));
  world.set_start_yaw_deg(std::fmod(world.start_yaw_deg() + 53.0 * static_cast<double>(seed), 360.0));
  return world;
}

StatusOr<RoamingAcquisitionRun> RunRoamingAcquisition(const proto::World& world, const RoamingAcquisitionOptions& options,
                                                      std::uint64_t seed) {
  if (options.steps < 1 || options.steps > 2000) return Status::Error("--steps must be 1..2000");
  if (!options.base.config.has_planning()) return Status::Error("the configuration has no planning options");
  if (!options.out_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(options.out_dir, error);
    if (error) return Status::Error("cannot create " + options.out_dir + ": " + error.message());
  }
  auto made = MakeLoop(world, options.base, seed);
  if (!made.ok()) return made.status();
  Loop& loop = made.value();
  RoamingAcquisitionRun run;
  run.seed = seed;
  if (Status s = RunExecutive(loop, options, &run); !s.ok()) return s;
  if (!options.out_dir.empty()) WriteRunFiles(loop, run, options.out_dir);
  return run;
}

}  // namespace rover
