#include "rover_server/manipulation/cache_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/geometry/pose2.h"
#include "rover_server/manipulation/cache_file.h"

namespace rover {
namespace {
constexpr double kShapeFactor = 0.6;  // solid of a rock / its sphere's (radii 1, 0.7-1, 0.55-0.9)
}

CacheModel::CacheModel(const proto::SampleCacheOptions& options) : options_(options) {
  record_.set_volume_m3(options_.volume_m3());
}

Status CacheModel::AttachFile(const std::string& path, bool create_if_missing) {
  StatusOr<proto::SampleCacheRecord> loaded = OpenCacheFile(path, create_if_missing, options_.volume_m3());
  if (!loaded.ok()) return loaded.status();
  std::lock_guard<std::mutex> lock(mutex_);
  record_ = *loaded;
  record_.set_volume_m3(options_.volume_m3());  // the cache's size is the options', not the file's
  path_ = path;
  return Status::Ok();
}

double CacheModel::BulkVolumeM3(double d) const {
  return kShapeFactor * kPi / 6.0 * d * d * d / options_.packing_fraction();
}

Status CacheModel::CheckRoom(double d) const {
  const double need = BulkVolumeM3(d);
  std::lock_guard<std::mutex> lock(mutex_);
  const double free = options_.volume_m3() - record_.used_m3();
  if (need <= free) return Status::Ok();
  char text[200];
  std::snprintf(text, sizeof(text),
                "the cache has no room: a %.1f cm sample needs about %.0f cm^3, %.0f of %.0f cm^3 are free",
                d * 100.0, need * 1e6, std::max(0.0, free) * 1e6, options_.volume_m3() * 1e6);
  return Status::Error(text);
}

Status CacheModel::Deposit(std::uint32_t id, double d) {
  const double need = BulkVolumeM3(d);
  std::lock_guard<std::mutex> lock(mutex_);
  record_.set_used_m3(std::min(options_.volume_m3(), record_.used_m3() + need));
  proto::CachedSampleRecord* sample = record_.add_samples();
  sample->set_sample_id(id);
  sample->set_diameter_m(d);
  sample->set_bulk_volume_m3(need);
  sample->set_volume_m3(kShapeFactor * kPi / 6.0 * d * d * d);
  return WriteLocked();
}

Status CacheModel::Annotate(std::uint32_t id, const proto::CachedSampleRecord& details) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (proto::CachedSampleRecord& s : *record_.mutable_samples()) {
    if (s.sample_id() != id) continue;
    const double bulk = s.bulk_volume_m3(), diameter = s.diameter_m(), volume = s.volume_m3();
    s.MergeFrom(details);
    s.set_sample_id(id);
    // The grasp's measure of the size stands: the segmentation's estimate was only its prior.
    s.set_bulk_volume_m3(bulk);
    s.set_diameter_m(diameter);
    s.set_volume_m3(volume);
    return WriteLocked();
  }
  return Status::Error("no sample " + std::to_string(id) + " is in the cache");
}

Status CacheModel::WriteLocked() const {
  if (path_.empty()) return Status::Ok();
  return WriteCacheFile(path_, record_);
}

double CacheModel::fraction_full() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return record_.used_m3() / options_.volume_m3();
}

double CacheModel::free_m3() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return options_.volume_m3() - record_.used_m3();
}

std::vector<std::uint32_t> CacheModel::sample_ids() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::uint32_t> ids;
  for (const auto& s : record_.samples()) ids.push_back(s.sample_id());
  return ids;
}

proto::SampleCacheRecord CacheModel::record() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return record_;
}

double CacheModel::used_m3() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return record_.used_m3();
}

void CacheModel::Restore(double used_m3, const std::vector<std::uint32_t>& sample_ids) {
  std::lock_guard<std::mutex> lock(mutex_);
  // Samples the record already describes (from its own file) keep their details.
  proto::SampleCacheRecord restored = record_;
  restored.clear_samples();
  for (std::uint32_t id : sample_ids) {
    proto::CachedSampleRecord* sample = restored.add_samples();
    sample->set_sample_id(id);
    for (const auto& known : record_.samples()) {
      if (known.sample_id() == id) *sample = known;
    }
  }
  restored.set_used_m3(std::clamp(std::isfinite(used_m3) ? used_m3 : 0.0, 0.0, options_.volume_m3()));
  record_ = std::move(restored);
  (void)WriteLocked();  // a failed write is retried by the next change
}

}  // namespace rover
