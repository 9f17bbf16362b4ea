#include "rover_server/manipulation/cache_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/geometry/pose2.h"

namespace rover {
namespace {
constexpr double kShapeFactor = 0.6;  // solid of a rock / its sphere's (radii 1, 0.7-1, 0.55-0.9)
}

CacheModel::CacheModel(const proto::SampleCacheOptions& options) : options_(options) {}

double CacheModel::BulkVolumeM3(double d) const {
  return kShapeFactor * kPi / 6.0 * d * d * d / options_.packing_fraction();
}

Status CacheModel::CheckRoom(double d) const {
  const double need = BulkVolumeM3(d);
  std::lock_guard<std::mutex> lock(mutex_);
  const double free = options_.volume_m3() - used_m3_;
  if (need <= free) return Status::Ok();
  char text[200];
  std::snprintf(text, sizeof(text),
                "the cache has no room: a %.1f cm sample needs about %.0f cm^3, %.0f of %.0f cm^3 are free",
                d * 100.0, need * 1e6, std::max(0.0, free) * 1e6, options_.volume_m3() * 1e6);
  return Status::Error(text);
}

void CacheModel::Deposit(std::uint32_t id, double d) {
  const double need = BulkVolumeM3(d);
  std::lock_guard<std::mutex> lock(mutex_);
  used_m3_ = std::min(options_.volume_m3(), used_m3_ + need);
  ids_.push_back(id);
}

double CacheModel::fraction_full() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return used_m3_ / options_.volume_m3();
}

double CacheModel::free_m3() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return options_.volume_m3() - used_m3_;
}

std::vector<std::uint32_t> CacheModel::sample_ids() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return ids_;
}

double CacheModel::used_m3() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return used_m3_;
}

void CacheModel::Restore(double used_m3, const std::vector<std::uint32_t>& sample_ids) {
  std::lock_guard<std::mutex> lock(mutex_);
  used_m3_ = std::clamp(std::isfinite(used_m3) ? used_m3 : 0.0, 0.0, options_.volume_m3());
  ids_ = sample_ids;
}

}  // namespace rover
