#pragma once

#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>

namespace rover {

// Lets a bounded number of channels write a bulk frame (a stereo pair, a map: the "latest" lane's
// large frames) at the same time, across every channel that shares the gate.
//
// Why: a camera frame published to every client at once makes every session encrypt and write
// ~128 KiB in the same instant; with 33 sessions that takes every I/O thread (and every core) for
// several milliseconds, and a commander's ack that arrives then waits behind all of them. Through
// the gate the bulk frames go one (or `slot_count`) at a time, so a thread and a core stay free for
// acks and commands, which are never gated. A slow consumer cannot hold a slot for long: the
// channel gives it back after ChannelOptions::bulk_slot_s even if its write has not finished.
//
// Thread-safe. A `grant` runs on the thread that released the slot, never inside Acquire.
class BulkWriteGate {
 public:
  // Called when a slot is handed to a waiter. Returns false when the waiter no longer wants it
  // (its channel closed): the slot then goes to the next waiter.
  using Grant = std::function<bool()>;

  // Not `slots`: Qt defines it as a macro, and the console includes this header.
  explicit BulkWriteGate(std::size_t slot_count) : free_(slot_count == 0 ? 1 : slot_count) {}

  // True when a slot was free and is now the caller's. Otherwise `grant` is queued (first come,
  // first served) and runs once a slot is the caller's.
  bool Acquire(Grant grant);
  // Gives a slot back (one that Acquire returned true for, or one a grant accepted).
  void Release();

  std::size_t free_slots() const;
  std::size_t waiting() const;

 private:
  mutable std::mutex mutex_;
  std::size_t free_;
  std::deque<Grant> waiters_;
};

}  // namespace rover
