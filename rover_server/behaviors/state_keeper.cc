#include "rover_server/behaviors/state_keeper.h"

#include <cmath>
#include <cstdio>

#include "proto/archive.pb.h"

namespace rover {

namespace {

constexpr char kRoverKey[] = "rover";
constexpr char kWorldMapKey[] = "world_map";

std::string Plural(std::size_t n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

}  // namespace

std::string StateKeeper::Restore(bool* arm_homed) {
  *arm_homed = false;
  std::string said;
  auto add = [&](const std::string& part) {
    if (part.empty()) return;
    said += (said.empty() ? "" : "; ") + part;
  };
  if (auto bytes = store_->Load(kRoverKey)) add(RestoreRover(*bytes, arm_homed));
  if (auto bytes = store_->Load(kWorldMapKey)) add(RestoreWorld(*bytes));
  return said;
}

std::string StateKeeper::RestoreRover(const std::string& bytes, bool* arm_homed) {
  proto::PersistedRoverState saved;
  if (!saved.ParseFromString(bytes)) return "the saved rover state does not parse; starting without it";
  if (!arm_) return "";
  std::vector<CatalogedSample> samples;
  for (const proto::PersistedSample& s : saved.samples()) {
    if (!std::isfinite(s.x_m()) || !std::isfinite(s.y_m()) || !std::isfinite(s.z_m()) || s.id() == 0) continue;
    samples.push_back({s.id(), {s.x_m(), s.y_m(), s.z_m()}, std::isfinite(s.size_m()) ? s.size_m() : 0.0});
  }
  arm_->catalog.Restore(samples, saved.next_sample_id());
  CacheModel& cache = arm_->controller->cache();
  cache.Restore(saved.cache_used_m3(), {saved.cache_sample_ids().begin(), saved.cache_sample_ids().end()});
  std::string said = "restored " + Plural(samples.size(), "known sample", "known samples") + ", the cache with " +
                     Plural(static_cast<std::size_t>(saved.cache_sample_ids_size()), "sample", "samples");
  char full[32];
  std::snprintf(full, sizeof(full), " (%.0f%% full)", 100.0 * cache.fraction_full());
  said += full;
  if (saved.arm_homed() && saved.arm_offsets_rad_size() == kArmJoints && saved.arm_encoders_rad_size() == kArmJoints) {
    const JointAngles now = arm_->controller->devices().arm->ReadJoints();
    bool same = true;
    for (int i = 0; i < kArmJoints; ++i) {
      same = same && std::abs(now[i] - saved.arm_encoders_rad(i)) <= kEncoderToleranceRad;
    }
    if (same) {
      MicroArmJoints offsets;
      for (int i = 0; i < kArmJoints; ++i) offsets[i] = saved.arm_offsets_rad(i);
      arm_->controller->RestoreHoming(offsets);
      *arm_homed = true;
      said += ", the arm's homing";
    } else {
      said += "; the arm's encoders read otherwise than when it was homed (a power cycle?): it homes again";
    }
  }
  return said;
}

std::string StateKeeper::RestoreWorld(const std::string& bytes) {
  if (!perception_) return "";
  proto::PersistedRoverState saved;
  if (!saved.ParseFromString(bytes) || saved.world_voxel_sums_m_size() != 3 * saved.world_voxel_counts_size()) {
    return "the saved world map does not parse; starting without it";
  }
  std::vector<WorldMap::Voxel> voxels(static_cast<std::size_t>(saved.world_voxel_counts_size()));
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    voxels[i].sum_m = {saved.world_voxel_sums_m(3 * i), saved.world_voxel_sums_m(3 * i + 1),
                       saved.world_voxel_sums_m(3 * i + 2)};
    voxels[i].count = saved.world_voxel_counts(static_cast<int>(i));
  }
  perception_->RestoreWorldMap(voxels, saved.world_maps_inserted());
  {
    std::lock_guard<std::mutex> lock(save_mutex_);
    saved_world_maps_ = saved.world_maps_inserted();
  }
  return "the world map (" + Plural(perception_->world_map_size(), "voxel", "voxels") + " from " +
         Plural(saved.world_maps_inserted(), "map", "maps") + ")";
}

Status StateKeeper::Save() {
  std::lock_guard<std::mutex> lock(save_mutex_);
  if (arm_) {
    proto::PersistedRoverState rover;
    for (const CatalogedSample& s : arm_->catalog.All()) {
      proto::PersistedSample* out = rover.add_samples();
      out->set_id(s.id);
      out->set_x_m(s.position_world_m.x());
      out->set_y_m(s.position_world_m.y());
      out->set_z_m(s.position_world_m.z());
      out->set_size_m(s.size_m);
    }
    rover.set_next_sample_id(arm_->catalog.next_id());
    const CacheModel& cache = arm_->controller->cache();
    for (std::uint32_t id : cache.sample_ids()) rover.add_cache_sample_ids(id);
    rover.set_cache_used_m3(cache.used_m3());
    rover.set_arm_homed(arm_->controller->homed());
    if (rover.arm_homed()) {
      for (double v : arm_->controller->EncoderOffsetsRad()) rover.add_arm_offsets_rad(v);
      for (double v : arm_->controller->devices().arm->ReadJoints()) rover.add_arm_encoders_rad(v);
    }
    if (Status s = store_->Save(kRoverKey, rover.SerializeAsString()); !s.ok()) return s;
  }
  if (perception_) {
    std::size_t maps = 0;
    std::vector<WorldMap::Voxel> voxels = perception_->WorldMapVoxels(&maps);
    if (maps == saved_world_maps_) return Status::Ok();
    proto::PersistedRoverState world;
    world.mutable_world_voxel_sums_m()->Reserve(static_cast<int>(3 * voxels.size()));
    for (const WorldMap::Voxel& v : voxels) {
      world.add_world_voxel_sums_m(v.sum_m.x());
      world.add_world_voxel_sums_m(v.sum_m.y());
      world.add_world_voxel_sums_m(v.sum_m.z());
      world.add_world_voxel_counts(v.count);
    }
    world.set_world_maps_inserted(static_cast<std::uint32_t>(maps));
    if (Status s = store_->Save(kWorldMapKey, world.SerializeAsString()); !s.ok()) return s;
    saved_world_maps_ = maps;
  }
  return Status::Ok();
}

}  // namespace rover
