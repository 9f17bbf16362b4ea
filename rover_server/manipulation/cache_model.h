#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "common/status/status.h"
#include "proto/manipulation.pb.h"
#include "proto/segmentation.pb.h"

namespace rover {

// The rover's belief about its sample cache (thesis fig. 3.24): each sample it deposited with its
// texture signature, pixel area, estimated volume, where and when it was found and its close-up,
// and how much room they took. Volumes are estimates from a sample's diameter, as the grasp
// measures it; the cache's own refusal stays the last word. With a file attached, every change is
// written through (cache_file.h) so the cache survives a restart. Thread-safe.
class CacheModel {
 public:
  explicit CacheModel(const proto::SampleCacheOptions& options);

  // Restores the record at `path` (or starts one when it is missing and `create_if_missing`) and
  // writes every later change to it. On error the model is unchanged and the reason says what was
  // wrong with the file and where the bad file was kept.
  Status AttachFile(const std::string& path, bool create_if_missing);

  // The cache volume a sample of this diameter takes: a flattened ellipsoid's solid (0.6 of the
  // sphere, the yard's rocks' typical shape) over the packing fraction.
  double BulkVolumeM3(double diameter_m) const;
  // OK when it fits; otherwise the reason, with the numbers.
  Status CheckRoom(double diameter_m) const;
  // Records a deposit. The model keeps it whatever happens; the error is a failed write of the
  // record file (the next change writes the whole record again).
  Status Deposit(std::uint32_t sample_id, double diameter_m);
  // Adds what the rest of the rover knows of a cached sample (signature, area, where found, the
  // close-up): the fields set in `details` replace the record's. False when no such sample is cached.
  Status Annotate(std::uint32_t sample_id, const proto::CachedSampleRecord& details);

  double fraction_full() const;
  double free_m3() const;
  std::vector<std::uint32_t> sample_ids() const;
  double used_m3() const;
  // What the cache held in an earlier run of the server (clamped to the cache's volume).
  void Restore(double used_m3, const std::vector<std::uint32_t>& sample_ids);
  proto::SampleCacheRecord record() const;

 private:
  Status WriteLocked() const;

  proto::SampleCacheOptions options_;
  mutable std::mutex mutex_;
  proto::SampleCacheRecord record_;
  std::string path_;  // empty: memory only
};

}  // namespace rover
