#include "common/net/bulk_write_gate.h"

#include <utility>

namespace rover {

bool BulkWriteGate::Acquire(Grant grant) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (free_ > 0) {
    --free_;
    return true;
  }
  waiters_.push_back(std::move(grant));
  return false;
}

void BulkWriteGate::Release() {
  for (;;) {
    Grant next;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (waiters_.empty()) {
        ++free_;
        return;
      }
      next = std::move(waiters_.front());
      waiters_.pop_front();
    }
    // Outside the lock: the grant may post, or even Acquire again.
    if (next && next()) return;
  }
}

std::size_t BulkWriteGate::free_slots() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return free_;
}

std::size_t BulkWriteGate::waiting() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return waiters_.size();
}

}  // namespace rover
