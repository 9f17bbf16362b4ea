#pragma once

#include <cstdint>
#include <mutex>
#include <vector>

#include "common/status/status.h"
#include "proto/manipulation.pb.h"

namespace rover {

// The rover's belief about its sample cache (thesis fig. 3.24: the approximate volume filled):
// what it deposited and how much room that took. Volumes are estimates from a sample's diameter,
// as the grasp measures it; the cache's own refusal stays the last word. Thread-safe.
class CacheModel {
 public:
  explicit CacheModel(const proto::SampleCacheOptions& options);

  // The cache volume a sample of this diameter takes: a flattened ellipsoid's solid (0.6 of the
  // sphere, the yard's rocks' typical shape) over the packing fraction.
  double BulkVolumeM3(double diameter_m) const;
  // OK when it fits; otherwise the reason, with the numbers.
  Status CheckRoom(double diameter_m) const;
  void Deposit(std::uint32_t sample_id, double diameter_m);

  double fraction_full() const;
  double free_m3() const;
  std::vector<std::uint32_t> sample_ids() const;
  double used_m3() const;
  // What the cache held in an earlier run of the server (clamped to the cache's volume).
  void Restore(double used_m3, const std::vector<std::uint32_t>& sample_ids);

 private:
  proto::SampleCacheOptions options_;
  mutable std::mutex mutex_;
  double used_m3_ = 0.0;
  std::vector<std::uint32_t> ids_;
};

}  // namespace rover
