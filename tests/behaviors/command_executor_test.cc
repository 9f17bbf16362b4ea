#include "rover_server/behaviors/command_executor.h"

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>

#include "rover_server/behaviors/drive_behaviors.h"
#include "tests/support/fake_drive.h"

namespace rover {
namespace {

using testing::FakeDrive;

proto::DriveOptions Options() {
  proto::DriveOptions d;
  d.set_max_distance_m(10);
  d.set_max_rotation_deg(360);
  d.set_increment_m(0.2);
  d.set_increment_deg(10);
  return d;
}

// Collects acks and lets a test wait, with a bound, until some arrive.
class AckRecorder {
 public:
  void operator()(const proto::CommandAck& ack) {
    std::lock_guard<std::mutex> lock(mutex_);
    acks_.push_back(ack);
    cv_.notify_all();
  }
  bool WaitForFinal(std::uint32_t sequence, double timeout_s = 10.0) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] {
      for (const auto& a : acks_) {
        if (a.sequence() == sequence && a.state() >= proto::ACK_COMPLETED) return true;
      }
      return false;
    });
  }
  std::vector<proto::CommandAck> For(std::uint32_t sequence) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<proto::CommandAck> out;
    for (const auto& a : acks_) {
      if (a.sequence() == sequence) out.push_back(a);
    }
    return out;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<proto::CommandAck> acks_;
};

class CommandExecutorTest : public ::testing::Test {
 protected:
  CommandExecutorTest() {
    hardware_.drive = &drive_;
    executor_ = std::make_unique<CommandExecutor>(&hardware_, &state_, 2,
                                                  [this](const proto::CommandAck& a) { recorder_(a); });
  }
  std::unique_ptr<Behavior> Drive(double m) { return std::make_unique<DriveDistanceBehavior>(m, Options()); }

  FakeDrive drive_;
  RoverHardware hardware_;
  RoverStateStore state_;
  AckRecorder recorder_;
  std::unique_ptr<CommandExecutor> executor_;
};

TEST_F(CommandExecutorTest, AcksFollowTheLifeCycleWithRisingProgress) {
  executor_->Submit(7, 1, Drive(0.6));
  ASSERT_TRUE(recorder_.WaitForFinal(1));
  const auto acks = recorder_.For(1);
  ASSERT_GE(acks.size(), 4u);
  EXPECT_EQ(acks.front().state(), proto::ACK_QUEUED);
  EXPECT_EQ(acks[1].state(), proto::ACK_EXECUTING);
  EXPECT_EQ(acks.back().state(), proto::ACK_COMPLETED);
  EXPECT_EQ(acks.back().progress_pct(), 100u);
  EXPECT_EQ(acks.back().client_id(), 7u);
  std::uint32_t last = 0;
  for (std::size_t i = 1; i + 1 < acks.size(); ++i) {
    EXPECT_EQ(acks[i].state(), proto::ACK_EXECUTING);
    EXPECT_GE(acks[i].progress_pct(), last);
    last = acks[i].progress_pct();
  }
  EXPECT_EQ(drive_.calls().size(), 3u);  // 0.6 m in 0.2 m bang-bang increments
  EXPECT_NEAR(state_.Snapshot().T_world_rover.x_m, 0.6, 1e-9);
}

TEST_F(CommandExecutorTest, CancelAllEndsActiveAndQueuedCommandsCancelled) {
  drive_.HoldMotions(true);
  executor_->Submit(1, 1, Drive(1.0));
  executor_->Submit(1, 2, Drive(1.0));
  ASSERT_TRUE(drive_.WaitForMotion(5.0));
  executor_->CancelAll("test stop");
  ASSERT_TRUE(recorder_.WaitForFinal(1));
  ASSERT_TRUE(recorder_.WaitForFinal(2));
  EXPECT_EQ(recorder_.For(1).back().state(), proto::ACK_CANCELLED);
  EXPECT_EQ(recorder_.For(1).back().reason(), proto::REASON_STOPPED);
  EXPECT_EQ(recorder_.For(2).back().state(), proto::ACK_CANCELLED);
  EXPECT_GE(drive_.stops(), 1);
  // The estimate holds what the drive did before the stop: half of one increment.
  EXPECT_NEAR(state_.Snapshot().T_world_rover.x_m, 0.1, 1e-9);
}

TEST_F(CommandExecutorTest, AFullQueueRejectsWithReason) {
  drive_.HoldMotions(true);
  executor_->Submit(1, 1, Drive(1.0));
  ASSERT_TRUE(drive_.WaitForMotion(5.0));
  executor_->Submit(1, 2, Drive(1.0));
  executor_->Submit(1, 3, Drive(1.0));
  executor_->Submit(1, 4, Drive(1.0));  // the queue holds 2
  ASSERT_TRUE(recorder_.WaitForFinal(4));
  EXPECT_EQ(recorder_.For(4).back().state(), proto::ACK_REJECTED);
  EXPECT_EQ(recorder_.For(4).back().reason(), proto::REASON_QUEUE_FULL);
  EXPECT_TRUE(executor_->IsPending(1, 2));
  EXPECT_FALSE(executor_->IsPending(1, 4));
  drive_.HoldMotions(false);
  ASSERT_TRUE(recorder_.WaitForFinal(3));
  EXPECT_EQ(recorder_.For(3).back().state(), proto::ACK_COMPLETED);
}

TEST_F(CommandExecutorTest, ShutdownCancelsWorkInProgressAndJoins) {
  drive_.HoldMotions(true);
  executor_->Submit(1, 1, Drive(1.0));
  ASSERT_TRUE(drive_.WaitForMotion(5.0));
  executor_->Shutdown();
  EXPECT_EQ(recorder_.For(1).back().state(), proto::ACK_CANCELLED);
  executor_->Submit(1, 2, Drive(1.0));
  EXPECT_EQ(recorder_.For(2).back().reason(), proto::REASON_SHUTTING_DOWN);
}

}  // namespace
}  // namespace rover
