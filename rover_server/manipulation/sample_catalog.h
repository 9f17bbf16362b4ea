#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "proto/segmentation.pb.h"

namespace rover {

struct CatalogedSample {
  std::uint32_t id = 0;
  Eigen::Vector3d position_world_m = Eigen::Vector3d::Zero();  // placed with the pose estimate
  double size_m = 0.0;                                         // diameter, 0 when unknown
  // What segmentation measured and the micro-camera saw (signature, pixel area, volume, when found,
  // the close-up), carried into the cache's record when the sample is acquired.
  proto::CachedSampleRecord details;
};

// Samples the rover knows by id: designated by the console or found by segmentation (thesis 3.5,
// table 3.1). Each is kept in the world frame, placed with the rover's pose estimate when it was
// seen, so a routine after a drive still finds it in the rover frame. Thread-safe.
class SampleCatalog {
 public:
  // `details`' found_world_m is filled in here from the pose.
  std::uint32_t Add(const Eigen::Vector3d& p_rover_m, double size_m, const Pose2& T_world_rover,
                    proto::CachedSampleRecord details = {});
  // Ids from here on are above `id` (those of samples already in the restored cache).
  void ReserveIdsThrough(std::uint32_t id);
  void SetCloseUp(std::uint32_t id, const std::string& png);
  std::optional<CatalogedSample> Find(std::uint32_t id) const;
  // Where the sample is now, in the rover frame of this pose estimate.
  std::optional<Eigen::Vector3d> InRover(std::uint32_t id, const Pose2& T_world_rover) const;
  void Remove(std::uint32_t id);  // collected into the cache
  std::size_t size() const;

  // Every sample, by id, and the id the next one gets: what a restart of the server keeps.
  std::vector<CatalogedSample> All() const;
  std::uint32_t next_id() const;
  // Replaces the catalog with samples kept from an earlier run. Ids stay as they were.
  void Restore(const std::vector<CatalogedSample>& samples, std::uint32_t next_id);

 private:
  mutable std::mutex mutex_;
  std::uint32_t next_id_ = 1;
  std::map<std::uint32_t, CatalogedSample> samples_;
};

}  // namespace rover
