#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <memory>
#include <mutex>
#include <string>

#include "common/camera/stereo_rig.h"
#include "common/status/status.h"
#include "proto/imagery.pb.h"
#include "proto/perception.pb.h"
#include "rover_server/behaviors/publisher.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/hardware/rover_hardware.h"
#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/perception/feature_tracker.h"
#include "rover_server/perception/pixel_locator.h"
#include "rover_server/perception/terrain_mapper.h"
#include "rover_server/perception/world_map.h"
#include "rover_server/segmentation/sample_segmenter.h"

namespace rover {

// The thesis's pipeline (DefaultTerrainMapOptions), the nominal simulated-camera calibration,
// a look after every motion, a 2 cm world map of at most a million voxels.
proto::PerceptionOptions DefaultPerceptionOptions();
Status ValidatePerceptionOptions(const proto::PerceptionOptions& options);

// Tells the operators of refused registrations without flooding their log: a featureless stretch
// refuses every look, so a run of refusals is one WARNING_LO event when it starts, a count every
// `summary_every` refusals, and one ACTIVITY_LO event with the count when a map is fused again.
class RegistrationRefusalLog {
 public:
  explicit RegistrationRefusalLog(std::uint64_t summary_every = 50) : summary_every_(summary_every) {}
  void Note(const RegistrationReport& registration, std::uint64_t frame_id, PublisherInterface* publisher);
  std::uint64_t refused_in_a_row() const { return refused_in_a_row_; }

 private:
  std::uint64_t summary_every_;
  std::uint64_t refused_in_a_row_ = 0, first_refused_frame_ = 0;
};

// The thesis's per-step perception (fig. 3.31): grab a stereo pair, build the terrain map through
// the calibrated rig, carry it into the rover frame, add it to the world map at the pose estimate,
// and publish the pair, the map and the world map. One instance on the command thread.
class PerceptionService {
 public:
  struct LookResult {
    const TerrainMap* map = nullptr;  // in the left camera frame, as computed; the service's own,
                                      // valid until its next Look
    proto::TerrainMapData data;   // the published form, rover frame
    std::uint64_t frame_id = 0;
    RegistrationReport registration;  // what the estimator made of the map
    double registration_map_ms = 0.0;  // the estimator's own map, when it has one
    double feature_tracking_ms = 0.0;  // when features are tracked
    // The left image's grey-level standard deviation: near 0 when the camera sees nothing (black,
    // saturated, a blank frame), so an empty map can be told from plain ground.
    double left_stddev = 0.0;
    cv::Mat left;  // the left image the map came from (shared, not copied), for the safety checks
  };

  // Loads the calibration named in `options` (relative to deploy_dir) and checks it against the
  // camera's image size once a first pair arrives.
  static StatusOr<std::unique_ptr<PerceptionService>> Create(const proto::PerceptionOptions& options,
                                                             const std::string& deploy_dir);

  // Takes a pair, maps it, hands the map to the state estimator, places it in the world map at
  // the updated estimate, and publishes when `publisher` is given. Errors name the reason (no
  // camera, a dropout, a calibration for another image size).
  StatusOr<LookResult> Look(RoverHardware& hardware, RoverStateStore& state, PublisherInterface* publisher);

  // A point the operator clicked in the left image of frame `frame_id` (the console's sample
  // designation), found in the right image and triangulated into the rover frame at that frame's
  // capture. Only the latest frame is kept: an older id, or a rover that has moved since the
  // capture (the point would be in the wrong place), is an error with the reason.
  struct ClickFix {
    PixelFix pixel;
    Eigen::Vector3d p_rover_m = Eigen::Vector3d::Zero();
  };
  StatusOr<ClickFix> LocateClick(std::uint64_t frame_id, double u_px, double v_px, const Pose2& rover_now) const;

  // Segments the latest frame for samples (thesis 3.5), into the service's own result (valid until
  // the next call). Errors say why: no frame yet, no segmentation for this calibration (no camera
  // mount), bad images (black, saturated, no texture).
  struct SegmentView {
    const Segmentation* segmentation = nullptr;
    std::uint64_t frame_id = 0;
    Pose2 pose;  // the estimate at capture
  };
  StatusOr<SegmentView> SegmentLatest();
  const proto::InterestOptions& interest_options() const { return options_.interest(); }

  // What publishes the sky camera's view with each look (the ground-truth tooling, outside the
  // autonomy: the composition root wires it). Returns nothing when there is no view to send.
  using SkySource = std::function<std::optional<proto::SkyImage>(double rover_time_s)>;
  void SetSkySource(SkySource source) { sky_source_ = std::move(source); }

  const StereoRig& rig() const { return rig_; }
  const CalibratedGeometry& geometry() const { return geometry_; }
  const proto::PerceptionOptions& options() const { return options_; }
  // What the mapper runs with: terrain_map, the preset file merged over it, the measured band.
  const proto::TerrainMapOptions& terrain_map_options() const { return mapper_.options(); }
  std::size_t world_map_size() const;
  // The world map's voxels and how many maps built it, and the map put back from them (a restart
  // of the server keeps it).
  std::vector<WorldMap::Voxel> WorldMapVoxels(std::size_t* maps_inserted) const;
  void RestoreWorldMap(const std::vector<WorldMap::Voxel>& voxels, std::size_t maps_inserted);

 private:
  PerceptionService(const proto::PerceptionOptions& options, const StereoRig& rig, TerrainMapper mapper);

  proto::PerceptionOptions options_;
  StereoRig rig_;
  CalibratedGeometry geometry_;
  TerrainMapper mapper_;
  TerrainMap map_;  // the latest map, rebuilt in place by each look
  std::unique_ptr<TerrainMapper> registration_mapper_;  // registration_map_preset_file's, or null
  std::unique_ptr<FeatureTracker> feature_tracker_;     // when feature_tracks.enabled
  TerrainMap registration_map_;
  mutable std::mutex world_mutex_;
  WorldMap world_;
  std::uint64_t next_frame_id_ = 1;
  RegistrationRefusalLog refusal_log_;
  // The latest pair, for designations by click.
  struct LatestFrame {
    std::uint64_t id = 0;
    cv::Mat left, right;
    Pose2 pose;  // the estimate at capture
  };
  mutable std::mutex latest_mutex_;
  LatestFrame latest_;
  std::optional<SampleSegmenter> segmenter_;
  std::string segmenter_error_;  // why there is none
  Segmentation segmentation_;
  SkySource sky_source_;
};

// Packs an 8-bit grey image for the wire (PNG: about a third of the raw size for camera images).
proto::Image EncodeGrayImage(const cv::Mat& gray);

}  // namespace rover
