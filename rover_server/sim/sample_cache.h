#pragma once

#include <cstdint>
#include <vector>

#include "common/status/status.h"

namespace rover {

// The sample cache on the front bench (thesis 2.1.1, fig. 3.24): finite volume, rocks packed at
// a fraction of it.
class SampleCache {
 public:
  SampleCache(double volume_m3, double packing_fraction);
  // Cache volume a rock of this solid volume takes up.
  double BulkVolumeM3(double solid_volume_m3) const { return solid_volume_m3 / packing_fraction_; }
  // Adds a sample, or refuses with the reason when it would not fit (nothing changes then).
  Status Deposit(std::uint32_t rock_id, double solid_volume_m3);
  double volume_m3() const { return volume_m3_; }
  double used_m3() const { return used_m3_; }
  double fraction_full() const { return used_m3_ / volume_m3_; }
  const std::vector<std::uint32_t>& sample_ids() const { return ids_; }

 private:
  double volume_m3_, packing_fraction_;
  double used_m3_ = 0.0;
  std::vector<std::uint32_t> ids_;
};

}  // namespace rover
