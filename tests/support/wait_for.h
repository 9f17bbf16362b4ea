#pragma once

#include <chrono>
#include <functional>
#include <thread>

namespace rover::testing {

// Polls `condition` until it holds or `timeout_s` passes. Every wait in the tests is bounded.
inline bool WaitFor(const std::function<bool()>& condition, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

}  // namespace rover::testing
