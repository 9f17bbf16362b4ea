#include "rover_server/server/authority.h"

namespace rover {

std::uint32_t AuthorityRegistry::Holder() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return holder_;
}

bool AuthorityRegistry::RequestIfFree(std::uint32_t client) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (holder_ == kNobody) holder_ = client;
  return holder_ == client;
}

std::uint32_t AuthorityRegistry::Take(std::uint32_t client, bool force) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::uint32_t previous = holder_;
  if (previous != kNobody && previous != client && !force) return kRefused;
  holder_ = client;
  return previous;
}

bool AuthorityRegistry::Release(std::uint32_t client) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (holder_ != client) return false;
  holder_ = kNobody;
  return true;
}

}  // namespace rover
