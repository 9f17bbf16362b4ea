#pragma once

#include <condition_variable>
#include <mutex>
#include <vector>

#include "rover_server/hardware/drive.h"

namespace rover::testing {

// A drive for behavior and executor tests: records calls, can be told to report a collision on a
// given call, and can hold a motion open until the test releases it or Stop() is called.
class FakeDrive : public DriveInterface {
 public:
  struct Call {
    enum Kind { kForward, kBackward, kTurnLeft, kTurnRight } kind;
    double duration_s;
  };

  DriveResult Forward(double d) override { return Run({Call::kForward, d}, speed_, 0.0); }
  DriveResult Backward(double d) override { return Run({Call::kBackward, d}, -speed_, 0.0); }
  DriveResult TurnInPlace(double d, TurnDirection dir) override {
    return Run({dir == TurnDirection::kLeft ? Call::kTurnLeft : Call::kTurnRight, d}, 0.0,
               dir == TurnDirection::kLeft ? rate_ : -rate_);
  }
  void Stop() override {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stops_;
    stopped_ = true;
    cv_.notify_all();
  }
  double NominalSpeedMPerS() const override { return speed_; }
  double NominalTurnRateRadPerS() const override { return rate_; }

  // Motions block until Release() (or Stop()) once this is set.
  void HoldMotions(bool hold) {
    std::lock_guard<std::mutex> lock(mutex_);
    hold_ = hold;
    cv_.notify_all();
  }
  void CollideOnCall(int index) { collide_on_ = index; }
  // Blocks until a motion is in progress (bounded).
  bool WaitForMotion(double timeout_s) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return in_motion_; });
  }
  std::vector<Call> calls() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return calls_;
  }
  int stops() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stops_;
  }

 private:
  DriveResult Run(Call call, double v, double w) {
    std::unique_lock<std::mutex> lock(mutex_);
    calls_.push_back(call);
    const int index = static_cast<int>(calls_.size()) - 1;
    stopped_ = false;
    in_motion_ = true;
    cv_.notify_all();
    cv_.wait_for(lock, std::chrono::seconds(10), [&] { return !hold_ || stopped_; });
    in_motion_ = false;
    DriveResult result;
    // A stopped motion ran for half its time; a collision ends it at a quarter.
    const double fraction = stopped_ ? 0.5 : index == collide_on_ ? 0.25 : 1.0;
    result.duration_s = call.duration_s * fraction;
    result.distance_m = v * result.duration_s;
    result.rotation_rad = w * result.duration_s;
    result.stopped = stopped_;
    result.collided = index == collide_on_;
    return result;
  }

  double speed_ = 0.04;
  double rate_ = 0.0349066;  // 2 deg/s
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Call> calls_;
  bool hold_ = false;
  bool stopped_ = false;
  bool in_motion_ = false;
  int stops_ = 0;
  int collide_on_ = -1;
};

}  // namespace rover::testing
