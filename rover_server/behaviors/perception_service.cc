#include "rover_server/behaviors/perception_service.h"

#include <chrono>
#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "common/framing/frame_codec.h"
#include "common/options/options_loader.h"
#include "rover_server/perception/terrain_mesh.h"
#include "rover_server/segmentation/segmentation_options.h"

namespace rover {

namespace {

// A terrain map's metric points carried into the rover frame, with their range sigmas; when
// `index` is given, each map point's position among them (-1 without a 3-D point).
void RoverFramePoints(const TerrainMap& map, const Eigen::Isometry3f& T_rover_left, std::vector<Eigen::Vector3f>* points,
                      std::vector<float>* range_sigma_m, std::vector<int>* index) {
  if (index) index->assign(map.points.size(), -1);
  for (std::size_t i = 0; i < map.points.size(); ++i) {
    const TerrainPoint& p = map.points[i];
    if (!p.has_xyz) continue;
    if (index) (*index)[i] = static_cast<int>(points->size());
    points->push_back(T_rover_left * p.p_left_m);
    range_sigma_m->push_back(p.range_sigma_m);
  }
}

}  // namespace

proto::PerceptionOptions DefaultPerceptionOptions() {
  proto::PerceptionOptions o;
  o.set_calibration_file("calibration/sim_stereo_256x243.yml");
  *o.mutable_terrain_map() = DefaultTerrainMapOptions();
  o.set_measured_epipolar_band(false);
  o.set_look_after_motion(true);
  o.set_publish_sky_image(true);
  o.set_world_map_voxel_m(0.02);
  o.set_world_map_max_voxels(1000000);
  // Coming up to a rock (the approach views, and segmentation's workspace 0.38-0.62 m ahead) parts
  // of it lie nearer than 0.2 m along the ray; 0.15 m measured better on both evaluations
  // (docs/terrain_maps.md, docs/segmentation.md).
  o.set_near_m(0.15);
  o.set_far_m(6.0);
  o.set_sky_calibration_file("calibration/sim_sky.textproto");
  proto::FeatureTrackOptions* tracks = o.mutable_feature_tracks();
  tracks->set_enabled(false);
  tracks->set_max_features(150);
  tracks->set_quality_level(0.01);
  tracks->set_min_distance_px(8);
  tracks->set_track_window_px(15);
  tracks->set_pyramid_levels(3);
  tracks->set_min_match_score(0.7);
  tracks->set_max_range_m(3.0);
  tracks->set_max_track_error(20);
  *o.mutable_segmentation() = DefaultSegmentationOptions();
  *o.mutable_interest() = DefaultInterestOptions();
  return o;
}

Status ValidatePerceptionOptions(const proto::PerceptionOptions& o) {
  if (o.calibration_file().empty()) return Status::Error("perception.calibration_file must name a stereo calibration");
  if (!(o.world_map_voxel_m() > 0.0) || o.world_map_max_voxels() == 0) {
    return Status::Error("perception.world_map_voxel_m and world_map_max_voxels must be > 0");
  }
  if (!(o.near_m() > 0.0) || !(o.far_m() > o.near_m())) return Status::Error("perception needs 0 < near_m < far_m");
  if (o.has_segmentation()) {
    if (Status s = ValidateSegmentationOptions(o.segmentation()); !s.ok()) return Status::Error("perception." + s.message());
  }
  if (o.has_interest()) {
    if (Status s = ValidateInterestOptions(o.interest()); !s.ok()) return Status::Error("perception." + s.message());
  }
  return ValidateTerrainMapOptions(o.terrain_map());
}

proto::Image EncodeGrayImage(const cv::Mat& gray) {
  proto::Image image;
  image.set_width(static_cast<std::uint32_t>(gray.cols));
  image.set_height(static_cast<std::uint32_t>(gray.rows));
  std::vector<unsigned char> png;
  if (cv::imencode(".png", gray, png, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
    image.set_encoding(proto::Image::ENCODING_PNG);
    image.set_data(png.data(), png.size());
  } else {
    const cv::Mat continuous = gray.isContinuous() ? gray : gray.clone();
    image.set_encoding(proto::Image::ENCODING_GRAY8);
    image.set_data(continuous.data, continuous.total());
  }
  return image;
}

StatusOr<std::unique_ptr<PerceptionService>> PerceptionService::Create(const proto::PerceptionOptions& options,
                                                                       const std::string& deploy_dir) {
  if (Status s = ValidatePerceptionOptions(options); !s.ok()) return s;
  std::filesystem::path path(options.calibration_file());
  if (path.is_relative()) path = std::filesystem::path(deploy_dir) / path;
  StatusOr<StereoRig> rig = ReadStereoRigYaml(path.string());
  if (!rig.ok()) return rig.status();
  proto::TerrainMapOptions map_options = options.terrain_map();
  if (!options.terrain_map_preset_file().empty()) {
    std::filesystem::path preset(options.terrain_map_preset_file());
    if (preset.is_relative()) preset = std::filesystem::path(deploy_dir) / preset;
    if (Status s = MergeTextProtoFile(preset.string(), &map_options); !s.ok()) {
      return Status::Error("perception.terrain_map_preset_file: " + s.message());
    }
  }
  auto mapper = TerrainMapper::Create(map_options);
  if (!mapper.ok()) return Status::Error("perception terrain map options: " + mapper.status().message());
  proto::PerceptionOptions resolved = options;
  // Options written before segmentation existed carry none: the defaults then.
  if (!resolved.has_segmentation()) *resolved.mutable_segmentation() = DefaultSegmentationOptions();
  if (!resolved.has_interest()) *resolved.mutable_interest() = DefaultInterestOptions();
  std::unique_ptr<PerceptionService> service(new PerceptionService(resolved, *rig, std::move(mapper).value()));
  // A calibration without the cameras' mount cannot place the workspace: the rover still maps,
  // and segment says why it cannot.
  auto segmenter = SampleSegmenter::Create(resolved.segmentation(), &service->geometry_);
  if (segmenter.ok()) {
    service->segmenter_.emplace(std::move(segmenter).value());
  } else {
    service->segmenter_error_ = segmenter.status().message();
  }
  if (resolved.feature_tracks().enabled()) {
    service->feature_tracker_ = std::make_unique<FeatureTracker>(resolved.feature_tracks());
  }
  if (!resolved.registration_map_preset_file().empty()) {
    proto::TerrainMapOptions registration_options = service->mapper_.options();
    std::filesystem::path preset(resolved.registration_map_preset_file());
    if (preset.is_relative()) preset = std::filesystem::path(deploy_dir) / preset;
    if (Status s = MergeTextProtoFile(preset.string(), &registration_options); !s.ok()) {
      return Status::Error("perception.registration_map_preset_file: " + s.message());
    }
    auto registration_mapper = TerrainMapper::Create(registration_options);
    if (!registration_mapper.ok()) {
      return Status::Error("perception registration map options: " + registration_mapper.status().message());
    }
    service->registration_mapper_ = std::make_unique<TerrainMapper>(std::move(registration_mapper).value());
  }
  return service;
}

PerceptionService::PerceptionService(const proto::PerceptionOptions& options, const StereoRig& rig, TerrainMapper mapper)
    : options_(options), rig_(rig), geometry_(rig, options.near_m(), options.far_m()), mapper_(std::move(mapper)),
      world_(options.world_map_voxel_m(), options.world_map_max_voxels()) {
  geometry_.CacheWholePixelRays();  // one geometry for every frame of the run
  if (options_.measured_epipolar_band()) {
    proto::TerrainMapOptions map_options = mapper_.options();
    map_options.set_epipolar_band_rows(static_cast<std::uint32_t>(std::ceil(geometry_.MaxCurveDeviationPx() + 0.5)));
    map_options.set_epipolar_slack_cols(1);
    mapper_ = std::move(TerrainMapper::Create(map_options).value());
  }
}

std::vector<WorldMap::Voxel> PerceptionService::WorldMapVoxels(std::size_t* maps_inserted) const {
  std::lock_guard<std::mutex> lock(world_mutex_);
  *maps_inserted = world_.maps_inserted();
  return world_.Voxels();
}

void PerceptionService::RestoreWorldMap(const std::vector<WorldMap::Voxel>& voxels, std::size_t maps_inserted) {
  std::lock_guard<std::mutex> lock(world_mutex_);
  world_.Restore(voxels, maps_inserted);
}

std::size_t PerceptionService::world_map_size() const {
  std::lock_guard<std::mutex> lock(world_mutex_);
  return world_.size();
}

void RegistrationRefusalLog::Note(const RegistrationReport& registration, std::uint64_t frame_id,
                                  PublisherInterface* publisher) {
  if (!publisher) return;
  const auto count_text = [&](std::uint64_t n) {
    return std::to_string(n) + " registration" + (n == 1 ? "" : "s") + " refused since frame " +
           std::to_string(first_refused_frame_);
  };
  if (registration.registered && !registration.fused) {
    if (refused_in_a_row_++ == 0) {
      first_refused_frame_ = frame_id;
      publisher->PublishEvent(proto::SEVERITY_WARNING_LO, "estimator",
                              "frame " + std::to_string(frame_id) + ": " + registration.summary +
                                  "; carrying on by dead reckoning (further refusals are counted)");
    } else if (summary_every_ > 0 && refused_in_a_row_ % summary_every_ == 0) {
      publisher->PublishEvent(proto::SEVERITY_WARNING_LO, "estimator",
                              "frame " + std::to_string(frame_id) + ": " + count_text(refused_in_a_row_) +
                                  "; still carrying on by dead reckoning");
    }
  } else if (registration.fused && refused_in_a_row_ > 0) {
    publisher->PublishEvent(proto::SEVERITY_ACTIVITY_LO, "estimator",
                            "frame " + std::to_string(frame_id) + ": registration fused again after " +
                                count_text(refused_in_a_row_));
    refused_in_a_row_ = 0;
  }
}

StatusOr<PerceptionService::LookResult> PerceptionService::Look(RoverHardware& hardware, RoverStateStore& state_store,
                                                                PublisherInterface* publisher) {
  if (!hardware.stereo) return Status::Error("this rover has no stereo camera");
  StatusOr<StereoFrame> frame = hardware.stereo->Capture();
  if (!frame.ok()) return Status::Error("stereo capture failed: " + frame.status().message());
  if (frame->left.cols != rig_.left.width() || frame->left.rows != rig_.left.height()) {
    return Status::Error("the calibration is for " + std::to_string(rig_.left.width()) + "x" +
                         std::to_string(rig_.left.height()) + " images but the cameras give " +
                         std::to_string(frame->left.cols) + "x" + std::to_string(frame->left.rows));
  }
  DangerRule danger;
  danger.max_range_m = mapper_.options().danger_distance_m();
  // Into the service's own map: its buffers and the mapper's scratch are reused every look.
  if (Status s = mapper_.Compute(frame->left, frame->right, geometry_, danger, &map_); !s.ok()) return s;

  LookResult result;
  result.map = &map_;
  result.frame_id = next_frame_id_++;
  {
    cv::Scalar mean, stddev;
    cv::meanStdDev(frame->left, mean, stddev);
    result.left_stddev = stddev[0];
  }
  result.left = frame->left;
  // The map in the rover frame, registered against the previous one and fused into the estimate
  // (thesis fig. 3.31: terrain map -> registration -> EKF) before anything is placed by the pose.
  const Eigen::Isometry3f T_rover_left = rig_.T_rover_leftcam.cast<float>();
  std::vector<Eigen::Vector3f> rover_points;
  std::vector<float> range_sigma_m;
  std::vector<int> published_index;
  RoverFramePoints(*result.map, T_rover_left, &rover_points, &range_sigma_m, &published_index);
  // Texture tracked since the previous pair, in the rover frame, for the estimator.
  std::vector<Eigen::Vector3f> tracked_previous, tracked_current;
  if (feature_tracker_) {
    const auto start = std::chrono::steady_clock::now();
    for (const FeaturePair& pair : feature_tracker_->Update(frame->left, frame->right, geometry_)) {
      tracked_previous.push_back(T_rover_left * pair.previous_left_m);
      tracked_current.push_back(T_rover_left * pair.current_left_m);
    }
    result.feature_tracking_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  if (registration_mapper_) {
    if (Status s = registration_mapper_->Compute(frame->left, frame->right, geometry_, danger, &registration_map_);
        !s.ok()) {
      return s;
    }
    std::vector<Eigen::Vector3f> dense_points;
    std::vector<float> dense_sigma_m;
    RoverFramePoints(registration_map_, T_rover_left, &dense_points, &dense_sigma_m, nullptr);
    result.registration_map_ms = registration_map_.times.total_ms;
    result.registration = state_store.ApplyTerrainMap(dense_points, dense_sigma_m, tracked_previous, tracked_current);
  } else {
    result.registration = state_store.ApplyTerrainMap(rover_points, range_sigma_m, tracked_previous, tracked_current);
  }
  refusal_log_.Note(result.registration, result.frame_id, publisher);
  const RoverStateSnapshot state = state_store.Snapshot();
  {
    std::lock_guard<std::mutex> lock(latest_mutex_);
    latest_.id = result.frame_id;
    latest_.left = frame->left.clone();
    latest_.right = frame->right.clone();
    latest_.pose = state.T_world_rover;
  }
  proto::TerrainMapData& data = result.data;
  data.set_frame_id(result.frame_id);
  data.set_rover_time_s(frame->stamp_s);
  data.mutable_estimate()->set_x_m(state.T_world_rover.x_m);
  data.mutable_estimate()->set_y_m(state.T_world_rover.y_m);
  data.mutable_estimate()->set_yaw_rad(state.T_world_rover.yaw_rad);
  data.set_time_ms(result.map->times.total_ms);
  data.set_final_step_px(mapper_.options().final_step_px());
  // Only metric points travel and mesh, indexed as they were gathered above.
  for (std::size_t i = 0; i < result.map->points.size(); ++i) {
    const TerrainPoint& p = result.map->points[i];
    if (published_index[i] < 0) continue;
    const Eigen::Vector3f& q = rover_points[published_index[i]];
    for (int k = 0; k < 3; ++k) data.add_points_xyz_m(q[k]);
    data.add_pixels_uv(p.u);
    data.add_pixels_uv(p.v);
    data.add_matches_uv(p.u_right);
    data.add_matches_uv(p.v_right);
    data.add_step_px(p.step_px);
  }
  for (std::uint32_t packed : result.map->interesting_uv) {
    data.add_interest_uv(packed & 0xffff);
    data.add_interest_uv(packed >> 16);
  }
  const TerrainMesh mesh = BuildTerrainMesh(*result.map, MeshOptionsFor(mapper_.options()));
  for (const auto& t : mesh.triangles) {
    const int a = published_index[mesh.vertices[t[0]]], b = published_index[mesh.vertices[t[1]]],
              c = published_index[mesh.vertices[t[2]]];
    if (a < 0 || b < 0 || c < 0) continue;
    data.add_triangles(a);
    data.add_triangles(b);
    data.add_triangles(c);
  }

  // The world map, placed by the filtered 2-D estimate on level ground.
  Eigen::Isometry3d T_world_rover = Eigen::Isometry3d::Identity();
  T_world_rover.translation() = Eigen::Vector3d(state.T_world_rover.x_m, state.T_world_rover.y_m, 0.0);
  T_world_rover.linear() = Eigen::AngleAxisd(state.T_world_rover.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  proto::WorldMapData world;
  {
    std::lock_guard<std::mutex> lock(world_mutex_);
    world_.Insert(T_world_rover, rover_points);
    for (const Eigen::Vector3f& p : world_.Points()) {
      for (int k = 0; k < 3; ++k) world.add_points_xyz_m(p[k]);
    }
    world.set_maps_inserted(static_cast<std::uint32_t>(world_.maps_inserted()));
  }
  world.set_rover_time_s(frame->stamp_s);

  if (publisher) {
    proto::Envelope pair = NewEnvelope();
    proto::StereoPair* stereo = pair.mutable_stereo_pair();
    stereo->set_frame_id(result.frame_id);
    stereo->set_rover_time_s(frame->stamp_s);
    *stereo->mutable_left() = EncodeGrayImage(frame->left);
    *stereo->mutable_right() = EncodeGrayImage(frame->right);
    publisher->PublishData(pair);
    proto::Envelope terrain = NewEnvelope();
    *terrain.mutable_terrain_map() = data;
    publisher->PublishData(terrain);
    proto::Envelope world_envelope = NewEnvelope();
    *world_envelope.mutable_world_map() = std::move(world);
    publisher->PublishData(world_envelope);
    if (options_.publish_sky_image() && sky_source_) {
      if (std::optional<proto::SkyImage> sky = sky_source_(frame->stamp_s)) {
        proto::Envelope sky_envelope = NewEnvelope();
        *sky_envelope.mutable_sky_image() = std::move(*sky);
        publisher->PublishData(sky_envelope);
      }
    }
  }
  return result;
}

StatusOr<PerceptionService::SegmentView> PerceptionService::SegmentLatest() {
  if (!segmenter_) return Status::Error("no segmentation for this calibration: " + segmenter_error_);
  std::lock_guard<std::mutex> lock(latest_mutex_);
  if (latest_.id == 0) return Status::Error("no stereo frame yet: look first");
  if (Status s = segmenter_->Segment(latest_.left, latest_.right, &segmentation_); !s.ok()) return s;
  return SegmentView{&segmentation_, latest_.id, latest_.pose};
}

StatusOr<PerceptionService::ClickFix> PerceptionService::LocateClick(std::uint64_t frame_id, double u_px, double v_px,
                                                                      const Pose2& rover_now) const {
  std::lock_guard<std::mutex> lock(latest_mutex_);
  if (latest_.id == 0) return Status::Error("no stereo frame yet: look first");
  if (frame_id != latest_.id) {
    return Status::Error("frame " + std::to_string(frame_id) + " is not the latest stereo frame (" +
                         std::to_string(latest_.id) + "): designate on the newest images");
  }
  const double moved_m = std::hypot(rover_now.x_m - latest_.pose.x_m, rover_now.y_m - latest_.pose.y_m);
  const double turned_rad = std::abs(std::remainder(rover_now.yaw_rad - latest_.pose.yaw_rad, 2.0 * kPi));
  if (moved_m > 0.01 || turned_rad > DegToRad(0.5)) {
    return Status::Error("the rover has moved since frame " + std::to_string(frame_id) + " was taken: look again");
  }
  if (!std::isfinite(u_px) || !std::isfinite(v_px)) return Status::Error("the clicked pixel is not a number");
  StatusOr<PixelFix> pixel = LocateClickedPixel(latest_.left, latest_.right, geometry_, static_cast<int>(std::lround(u_px)),
                                                static_cast<int>(std::lround(v_px)));
  if (!pixel.ok()) return pixel.status();
  ClickFix fix;
  fix.pixel = *pixel;
  fix.p_rover_m = rig_.T_rover_leftcam * pixel->p_left_m.cast<double>();
  return fix;
}

}  // namespace rover
