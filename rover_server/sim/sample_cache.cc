#include "rover_server/sim/sample_cache.h"

#include <cstdio>

namespace rover {

SampleCache::SampleCache(double volume_m3, double packing_fraction)
    : volume_m3_(volume_m3), packing_fraction_(packing_fraction) {}

Status SampleCache::Deposit(std::uint32_t rock_id, double solid_volume_m3) {
  const double bulk = BulkVolumeM3(solid_volume_m3);
  if (used_m3_ + bulk > volume_m3_) {
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "the cache is full: sample %u needs %.0f cm^3, %.0f of %.0f cm^3 are free",
                  rock_id, bulk * 1e6, (volume_m3_ - used_m3_) * 1e6, volume_m3_ * 1e6);
    return Status::Error(buf);
  }
  used_m3_ += bulk;
  ids_.push_back(rock_id);
  return Status::Ok();
}

}  // namespace rover
