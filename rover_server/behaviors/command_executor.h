#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "proto/commands.pb.h"
#include "rover_server/behaviors/behavior.h"
#include "rover_server/behaviors/publisher.h"

namespace rover {

// Runs behaviors one at a time on its own thread, in the order submitted, and reports each one's
// life cycle as acks: QUEUED, EXECUTING with progress, then COMPLETED | FAILED | CANCELLED (or
// REJECTED when the queue is full). The rover never waits on a client: acks go to a sink that
// must not block.
class CommandExecutor {
 public:
  // How a cancellation for the commander's lost link begins (CancelAll's `why`), so an
  // autonomous routine can tell its end cause from an operator's stop.
  static constexpr const char* kLinkLostPrefix = "the commander's link was lost";

  using AckSink = std::function<void(const proto::CommandAck& ack)>;

  struct Activity {
    std::string active_command;  // empty when idle
    bool autonomous = false;     // the active command's Behavior::Autonomous()
    std::uint32_t progress_pct = 0;
    std::size_t queued = 0;
  };

  // `perception` and `publisher` may be null (no cameras, nobody listening).
  CommandExecutor(RoverHardware* hardware, RoverStateStore* state, std::size_t max_queued,
                  AckSink sink, PerceptionService* perception = nullptr, PublisherInterface* publisher = nullptr);
  ~CommandExecutor();
  CommandExecutor(const CommandExecutor&) = delete;
  CommandExecutor& operator=(const CommandExecutor&) = delete;

  void Submit(std::uint32_t client_id, std::uint32_t sequence, std::unique_ptr<Behavior> behavior);

  // The safety monitor's options for the behaviors from now on (validated; enabled false: none).
  void SetSafetyOptions(const proto::SafetyOptions& options);

  // Cancels the active behavior (stopping the drive) and every queued one. `why` goes in the acks.
  void CancelAll(const std::string& why);

  // True while a command with this client and sequence is queued or executing.
  bool IsPending(std::uint32_t client_id, std::uint32_t sequence) const;

  Activity Current() const;

  // The name of a navigation routine (goto, roam, the executive's autonomy_start) that is
  // executing or queued, or empty.
  std::string PendingNavigationRoutine() const;

  // Cancels everything and joins the worker. Idempotent; the destructor calls it.
  void Shutdown();

 private:
  struct Job {
    std::uint32_t client_id;
    std::uint32_t sequence;
    std::unique_ptr<Behavior> behavior;
    std::string name;
  };

  void WorkerLoop();
  void Emit(const Job& job, proto::AckState state, std::uint32_t progress_pct,
            proto::Reason reason, const std::string& message,
            const proto::ArmRoutineResult* arm_result = nullptr,
            const proto::SegmentResult* segment_result = nullptr,
            const proto::NavigationResult* navigation_result = nullptr,
            const proto::AutonomyStatus* autonomy_status = nullptr) const;

  RoverHardware* hardware_;
  RoverStateStore* state_;
  PerceptionService* perception_;
  PublisherInterface* publisher_;
  proto::SafetyOptions safety_;  // read on the worker thread only, set before the first Submit
  std::size_t max_queued_;
  AckSink sink_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Job> queue_;
  std::unique_ptr<Job> active_;
  std::uint32_t active_progress_pct_ = 0;
  std::atomic<bool> cancel_active_{false};
  std::string cancel_reason_;
  bool shutting_down_ = false;
  std::thread worker_;
};

}  // namespace rover
