#pragma once

#include <cstdint>
#include <mutex>
#include <string>

namespace rover {

// Who may command the rover: at most one client at a time; everyone else observes.
// Thread-safe.
class AuthorityRegistry {
 public:
  static constexpr std::uint32_t kNobody = 0;

  std::uint32_t Holder() const;

  // Grants authority when no one holds it. Returns whether `client` now holds it.
  bool RequestIfFree(std::uint32_t client);

  // Takes authority; with `force` even from another holder. Returns the previous holder (kNobody
  // if none, `client` itself if it already held it), or kRefused when another client holds it and
  // force is false.
  static constexpr std::uint32_t kRefused = 0xffffffffu;
  std::uint32_t Take(std::uint32_t client, bool force);

  // Gives authority up if `client` holds it. Returns whether it did.
  bool Release(std::uint32_t client);

 private:
  mutable std::mutex mutex_;
  std::uint32_t holder_ = kNobody;
};

}  // namespace rover
