#include "rover_server/behaviors/command_executor.h"

#include <algorithm>
#include <cmath>

namespace rover {

CommandExecutor::CommandExecutor(RoverHardware* hardware, RoverStateStore* state,
                                 std::size_t max_queued, AckSink sink, PerceptionService* perception,
                                 PublisherInterface* publisher)
    : hardware_(hardware), state_(state), perception_(perception), publisher_(publisher), max_queued_(max_queued),
      sink_(std::move(sink)) {
  worker_ = std::thread([this] { WorkerLoop(); });
}

CommandExecutor::~CommandExecutor() { Shutdown(); }

void CommandExecutor::Emit(const Job& job, proto::AckState state, std::uint32_t progress_pct,
                           proto::Reason reason, const std::string& message,
                           const proto::ArmRoutineResult* arm_result,
                           const proto::SegmentResult* segment_result,
                           const proto::NavigationResult* navigation_result,
                           const proto::AutonomyStatus* autonomy_status) const {
  proto::CommandAck ack;
  ack.set_sequence(job.sequence);
  ack.set_client_id(job.client_id);
  ack.set_state(state);
  ack.set_progress_pct(progress_pct);
  ack.set_reason(reason);
  ack.set_message(message);
  ack.set_command_name(job.name);
  if (arm_result) *ack.mutable_arm_result() = *arm_result;
  if (segment_result) *ack.mutable_segment_result() = *segment_result;
  if (navigation_result) *ack.mutable_navigation_result() = *navigation_result;
  if (autonomy_status) *ack.mutable_autonomy_status() = *autonomy_status;
  sink_(ack);
}

void CommandExecutor::SetSafetyOptions(const proto::SafetyOptions& options) {
  std::lock_guard<std::mutex> lock(mutex_);
  safety_ = options;
}

void CommandExecutor::Submit(std::uint32_t client_id, std::uint32_t sequence,
                             std::unique_ptr<Behavior> behavior) {
  Job job{client_id, sequence, std::move(behavior), ""};
  job.name = job.behavior->Name();
  std::unique_lock<std::mutex> lock(mutex_);
  if (shutting_down_) {
    lock.unlock();
    Emit(job, proto::ACK_REJECTED, 0, proto::REASON_SHUTTING_DOWN, "the server is shutting down");
    return;
  }
  if (queue_.size() >= max_queued_) {
    const std::size_t queued = queue_.size();
    lock.unlock();
    Emit(job, proto::ACK_REJECTED, 0, proto::REASON_QUEUE_FULL,
         std::to_string(queued) + " commands already queued; wait or stop");
    return;
  }
  // QUEUED goes out under the lock so it can never follow this job's EXECUTING ack.
  Emit(job, proto::ACK_QUEUED, 0, proto::REASON_NONE,
       queue_.empty() && !active_ ? "queued, starting" : "queued behind " +
                                                             std::to_string(queue_.size() + (active_ ? 1 : 0)) +
                                                             " command(s)");
  queue_.push_back(std::move(job));
  wake_.notify_one();
}

void CommandExecutor::CancelAll(const std::string& why) {
  std::deque<Job> dropped;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    dropped.swap(queue_);
    if (active_) {
      cancel_reason_ = why;
      cancel_active_ = true;
    }
  }
  if (hardware_->drive) hardware_->drive->Stop();
  if (hardware_->arm) hardware_->arm->Stop();
  for (const Job& job : dropped) {
    Emit(job, proto::ACK_CANCELLED, 0, proto::REASON_STOPPED, "cancelled before it started: " + why);
  }
}

bool CommandExecutor::IsPending(std::uint32_t client_id, std::uint32_t sequence) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (active_ && active_->client_id == client_id && active_->sequence == sequence) return true;
  for (const Job& job : queue_) {
    if (job.client_id == client_id && job.sequence == sequence) return true;
  }
  return false;
}

std::string CommandExecutor::PendingNavigationRoutine() const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto is_routine = [](const std::string& name) { return name == "goto" || name == "roam" || name == "autonomy_start"; };
  if (active_ && is_routine(active_->name)) return active_->name;
  for (const Job& job : queue_) {
    if (is_routine(job.name)) return job.name;
  }
  return "";
}

CommandExecutor::Activity CommandExecutor::Current() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Activity activity;
  if (active_) {
    activity.active_command = active_->name;
    activity.autonomous = active_->behavior->Autonomous();
    activity.progress_pct = active_progress_pct_;
  }
  activity.queued = queue_.size();
  return activity;
}

void CommandExecutor::Shutdown() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (shutting_down_ && !worker_.joinable()) return;
    shutting_down_ = true;
  }
  CancelAll("the server is shutting down");
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void CommandExecutor::WorkerLoop() {
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return shutting_down_ || !queue_.empty(); });
      if (queue_.empty()) return;  // shutting down with nothing left
      active_ = std::make_unique<Job>(std::move(queue_.front()));
      queue_.pop_front();
      active_progress_pct_ = 0;
      cancel_active_ = shutting_down_;
      if (shutting_down_) cancel_reason_ = "the server is shutting down";
    }
    const Job& job = *active_;
    Emit(job, proto::ACK_EXECUTING, 0, proto::REASON_NONE, "started");

    std::uint32_t last_pct = 0;
    BehaviorContext context;
    context.hardware = hardware_;
    context.state = state_;
    context.perception = perception_;
    context.publisher = publisher_;
    proto::SafetyOptions safety;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      safety = safety_;
    }
    context.safety = &safety;
    context.cancelled = [this] { return cancel_active_.load(); };
    context.cancel_reason = [this] {
      std::lock_guard<std::mutex> lock(mutex_);
      return cancel_reason_;
    };
    context.report_progress = [&](double fraction) {
      if (!std::isfinite(fraction)) return;
      const auto pct = static_cast<std::uint32_t>(std::lround(std::clamp(fraction, 0.0, 1.0) * 100));
      if (pct == last_pct) return;
      last_pct = pct;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        active_progress_pct_ = pct;
      }
      // A finished behavior reports 100 in its final ack, not as progress.
      if (pct < 100) Emit(job, proto::ACK_EXECUTING, pct, proto::REASON_NONE, "");
    };

    Outcome outcome;
    try {
      outcome = job.behavior->Run(context);
    } catch (const std::exception& e) {
      outcome = Outcome::Failed(proto::REASON_INTERNAL, std::string("behavior threw: ") + e.what());
    }
    if (outcome.state == proto::ACK_CANCELLED) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!cancel_reason_.empty()) outcome.message += " (" + cancel_reason_ + ")";
    }
    Emit(job, outcome.state, outcome.state == proto::ACK_COMPLETED ? 100 : last_pct,
         outcome.reason, outcome.message, outcome.has_arm_result ? &outcome.arm_result : nullptr,
         outcome.has_segment_result ? &outcome.segment_result : nullptr,
         outcome.has_navigation_result ? &outcome.navigation_result : nullptr,
         outcome.has_autonomy_status ? &outcome.autonomy_status : nullptr);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      active_.reset();
      cancel_active_ = false;
      cancel_reason_.clear();
    }
  }
}

}  // namespace rover
