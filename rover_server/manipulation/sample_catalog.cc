#include "rover_server/manipulation/sample_catalog.h"

#include <algorithm>

namespace rover {

std::uint32_t SampleCatalog::Add(const Eigen::Vector3d& p, double size_m, const Pose2& pose,
                                 proto::CachedSampleRecord details) {
  const Pose2 planar = pose.Compose({p.x(), p.y(), 0.0});
  std::lock_guard<std::mutex> lock(mutex_);
  const std::uint32_t id = next_id_++;
  details.set_sample_id(id);
  details.mutable_found_world_m()->set_x(planar.x_m);
  details.mutable_found_world_m()->set_y(planar.y_m);
  details.mutable_found_world_m()->set_z(p.z());
  samples_[id] = {id, {planar.x_m, planar.y_m, p.z()}, size_m, std::move(details)};
  return id;
}

void SampleCatalog::ReserveIdsThrough(std::uint32_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  next_id_ = std::max(next_id_, id + 1);
}

void SampleCatalog::SetCloseUp(std::uint32_t id, const std::string& png) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = samples_.find(id);
  if (it != samples_.end()) it->second.details.set_close_up_png(png);
}

std::optional<CatalogedSample> SampleCatalog::Find(std::uint32_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = samples_.find(id);
  if (it == samples_.end()) return std::nullopt;
  return it->second;
}

std::optional<Eigen::Vector3d> SampleCatalog::InRover(std::uint32_t id, const Pose2& pose) const {
  const std::optional<CatalogedSample> s = Find(id);
  if (!s) return std::nullopt;
  const Pose2 local = pose.Inverse().Compose({s->position_world_m.x(), s->position_world_m.y(), 0.0});
  return Eigen::Vector3d(local.x_m, local.y_m, s->position_world_m.z());
}

void SampleCatalog::Remove(std::uint32_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  samples_.erase(id);
}

std::size_t SampleCatalog::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return samples_.size();
}

std::vector<CatalogedSample> SampleCatalog::All() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<CatalogedSample> out;
  for (const auto& [id, sample] : samples_) out.push_back(sample);
  return out;
}

std::uint32_t SampleCatalog::next_id() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return next_id_;
}

void SampleCatalog::Restore(const std::vector<CatalogedSample>& samples, std::uint32_t next_id) {
  std::lock_guard<std::mutex> lock(mutex_);
  samples_.clear();
  next_id_ = std::max<std::uint32_t>(next_id, 1);
  for (const CatalogedSample& s : samples) {
    samples_[s.id] = s;
    next_id_ = std::max(next_id_, s.id + 1);  // a new sample never takes a kept one's id
  }
}

}  // namespace rover
