#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "common/status/status.h"
#include "proto/perception.pb.h"
#include "rover_server/perception/haar_wavelet.h"
#include "rover_server/perception/ncc_matcher.h"
#include "rover_server/perception/texture_signature.h"
#include "rover_server/perception/stereo_geometry.h"
#include "rover_server/perception/terrain_map.h"

namespace rover {

// The thesis's defaults for TerrainMapOptions (3.1): level-2 Haar at threshold 4, windows 8 and
// 4, step 16 down to 4, 7x7 correlation at 0.80, a +/-10 row and +/-8 column band, subpixel on.
proto::TerrainMapOptions DefaultTerrainMapOptions();
// For rectified pairs from elsewhere (rover_lab stereo --rectified, the Middlebury benchmark):
// the thesis's defaults with no rover in the picture — the whole image is searched, rows are
// epipolar lines, and the interest threshold is the one measured on the Middlebury cones pair.
proto::TerrainMapOptions RectifiedPairOptions();
Status ValidateTerrainMapOptions(const proto::TerrainMapOptions& options);

// Which points are "dangerous" and so refined at the next level (3.1.6). With metric geometry a
// point is dangerous when closer than max_range_m; without it (or when min_disparity_px > 0),
// when its disparity is at least min_disparity_px. With neither, every matched point is.
struct DangerRule {
  double max_range_m = 0.0;
  double min_disparity_px = 0.0;
};

// Which points DropInconsistentPoints drops (TerrainMapOptions.consistency_*): depth is range
// with metric geometry, else disparity, and deviations are fractions of a depth.
struct ConsistencyRule {
  // A point whose depth departs from the median depth of the other points within radius_px
  // image pixels by more than max_deviation times that median.
  double radius_px = 0.0;
  double max_deviation = 0.0;
  // With min_support > 0 a point that fails that test is still kept when at least min_support of
  // those neighbours lie within max_deviation of its own depth.
  int min_support = 0;
  // The median cannot judge a point with fewer than two neighbours within radius_px; such a point
  // is kept, unless isolated_radius_px > 0: then it is dropped when points lie within
  // isolated_radius_px of it and none of them within isolated_max_deviation of its depth (a
  // mismatch among the matches around it). A point with no neighbour even there is kept (a lone
  // pebble has nothing to disagree with).
  double isolated_radius_px = 0.0;
  double isolated_max_deviation = 0.0;
};

// Drops the points of `map` that `rule` calls inconsistent, every point judged against the
// unfiltered map. TerrainMapOptions.consistency_radius_px runs it after the last level.
void DropInconsistentPoints(const ConsistencyRule& rule, TerrainMap* map);

// Drops the points of `map` within range_m of the left camera that lie more than margin_m below
// the rover frame's ground plane (z = 0), the left camera at T_rover_left
// (TerrainMapOptions.max_below_wheel_plane_m). Points without 3-D coordinates are kept.
void DropPointsBelowWheelPlane(const Eigen::Isometry3d& T_rover_left, double margin_m, double range_m,
                               TerrainMap* map);

// Texture- and distance-adaptive semi-sparse stereo (thesis 3.1): Haar wavelet, texture
// signature against the ground's, interest points from a coarse grid, epipolar correlation with
// subpixel fits, triangulation, and refinement around dangerous points down to the final level.
// Reuses its buffers from frame to frame, so a mapper serves one thread at a time.
class TerrainMapper {
 public:
  static StatusOr<TerrainMapper> Create(const proto::TerrainMapOptions& options);

  // Builds the map of one pair. Errors (not crashes) for images of different sizes, not 8-bit
  // single-channel, or too small for the windows. A textureless pair gives an empty map.
  StatusOr<TerrainMap> Compute(const cv::Mat& left, const cv::Mat& right, const StereoGeometry& geometry,
                               const DangerRule& danger);
  // The same map, written over `map` (whose old contents are dropped) so that its buffers, and
  // the mapper's scratch, are reused from frame to frame: the way OpenCV's matchers reuse their
  // output arrays. At Level 1 a fresh map and matcher cost megabytes of new pages a frame.
  Status Compute(const cv::Mat& left, const cv::Mat& right, const StereoGeometry& geometry, const DangerRule& danger,
                 TerrainMap* map);

  const proto::TerrainMapOptions& options() const { return options_; }

 private:
  // One Compute call, stage by stage (terrain_mapper_frame.h).
  class Frame;

  explicit TerrainMapper(const proto::TerrainMapOptions& options) : options_(options) {}
  bool IsInteresting(const float signature[kHaarChannels], const float ground[kHaarChannels]) const;

  struct Candidate {
    int u, v;
    float parent_disparity;  // NaN at the first level
  };

  proto::TerrainMapOptions options_;
  std::vector<unsigned char> level_of_;   // per pixel: the level that examined it (0 = none yet)
  std::vector<int> point_index_;          // per pixel: the map point found there (growth only)
  std::vector<float> parent_disparity_;  // per pixel: disparity of the point that scheduled it
  // The texture signature depends only on a pixel's level-1 coefficient (u >> 1, v >> 1), so the
  // dense levels' 2x2 blocks of candidates share one: computed once per frame, stamped with the
  // frame it was computed in.
  std::vector<std::array<float, kHaarChannels>> signature_cache_;
  std::vector<std::uint32_t> signature_stamp_;
  std::uint32_t frame_ = 0;
  // Scratch reused between frames.
  HaarPyramid pyramid_;
  HaarScratch haar_scratch_;
  TextureField field_;
  std::optional<NccMatcher> matcher_;
  std::vector<Candidate> interesting_, unmatched_;
  std::vector<NccMatch> run_matches_;
  std::vector<int> run_u_, run_lo_, run_hi_;
  std::vector<Candidate> grow_pending_;
  std::vector<int> grow_tried_with_;
};

}  // namespace rover
