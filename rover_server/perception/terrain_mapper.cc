#include "rover_server/perception/terrain_mapper.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "rover_server/perception/haar_wavelet.h"
#include "rover_server/perception/ncc_matcher.h"
#include "rover_server/perception/terrain_mapper_frame.h"
#include "rover_server/perception/texture_signature.h"

// The mapper's options, its entry point, and the frame's first stage (the textures). The levels,
// the growth and the filters are in terrain_mapper_levels.cc, terrain_mapper_growth.cc and
// terrain_mapper_filters.cc.

namespace rover {

using terrain_mapper_internal::Clock;
using terrain_mapper_internal::Ms;

namespace {

bool IsPowerOfTwo(std::uint32_t v) { return v != 0 && (v & (v - 1)) == 0; }

PixelBox BoxFromFractions(const double* f, int width, int height) {
  return {static_cast<int>(std::lround(f[0] * width)), static_cast<int>(std::lround(f[1] * height)),
          static_cast<int>(std::lround(f[2] * width)), static_cast<int>(std::lround(f[3] * height))};
}

// Per image row, the median signature of points sampled along rows 8 px apart within +-8 rows,
// channel by channel. Most of a row is ground, so the median is the ground at that distance.
void RowMedianGround(const TextureField& field, int width, std::vector<std::array<float, kHaarChannels>>* ground) {
  const int rows = static_cast<int>(ground->size());
  constexpr int kRowStep = 4, kColStep = 8, kHalfBand = 8;
  std::vector<std::array<float, kHaarChannels>> sampled;
  std::vector<float> values;
  for (int v = 0; v < rows; v += kRowStep) {
    std::array<float, kHaarChannels> median{};
    for (int c = 0; c < kHaarChannels; ++c) {
      values.clear();
      for (int vv = std::max(0, v - kHalfBand); vv <= std::min(rows - 1, v + kHalfBand); vv += kRowStep) {
        for (int u = kColStep / 2; u < width; u += kColStep) {
          float s[kHaarChannels];
          field.AtFloat(u, vv, s);
          values.push_back(s[c]);
        }
      }
      std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2), values.end());
      median[c] = values[values.size() / 2];
    }
    for (int vv = v; vv < std::min(rows, v + kRowStep); ++vv) (*ground)[vv] = median;
  }
}

}  // namespace

proto::TerrainMapOptions DefaultTerrainMapOptions() {
  proto::TerrainMapOptions o;
  o.set_wavelet_levels(2);
  o.set_wavelet_threshold(4.0);
  o.set_level1_window(8);
  o.set_level2_window(4);
  // Two soil patches low in the image, either side of the centre, between the front wheels.
  for (double f : {0.30, 0.84, 0.46, 0.97, 0.54, 0.84, 0.70, 0.97}) o.add_ground_patch_fractions(f);
  o.set_initial_step_px(16);
  o.set_final_step_px(4);
  o.set_interest_measure(proto::INTEREST_L1);
  // The thesis gives no value for the interest threshold; 0.7 (in the L1 sum of the three
  // channels' fractions, each in [0, 1]) separates the simulated yard's rock from its soil:
  // rocks score 0.9 and above, soil mostly under 0.3 (rover_lab eval stereo).
  o.set_interest_threshold(0.7);
  // Thesis 3.1.3: search "in an area where we expect to find obstacles (between the rover
  // wheels)": the ground in front, below the horizon, less the image's extreme corners.
  for (double f : {0.05, 0.4, 0.95, 1.0}) o.add_search_area_fractions(f);
  o.set_correlation_window(7);
  o.set_correlation_threshold(0.80);
  o.set_epipolar_band_rows(0);
  o.set_epipolar_slack_cols(8);
  o.set_max_row_offset_px(10);
  o.set_min_disparity_px(0.0);
  o.set_max_disparity_px(64.0);
  o.set_subpixel(true);
  o.set_left_right_check(false);
  o.set_left_right_tolerance_px(1.0);
  o.set_refine_disparity_radius_px(0.0);
  o.set_danger_distance_m(1.5);
  o.set_uniqueness_margin(0.0);
  o.set_ground_model(proto::GROUND_BOTTOM_PATCHES);
  o.set_half_window_min_score(0.0);
  o.set_inherit_interest_below_step_px(0);
  o.set_min_peak_sharpness(0.0);
  o.set_consistency_radius_px(0.0);
  o.set_consistency_max_range_deviation(0.0);
  o.set_place_at_texture_centroid(false);
  o.set_grow_disparity_radius_px(0.0);
  o.set_grow_correlation_threshold(0.6);
  return o;
}

proto::TerrainMapOptions RectifiedPairOptions() {
  proto::TerrainMapOptions o = DefaultTerrainMapOptions();
  o.clear_search_area_fractions();
  for (double f : {0.0, 0.0, 1.0, 1.0}) o.add_search_area_fractions(f);
  o.set_interest_threshold(0.15);
  o.set_epipolar_band_rows(0);
  o.set_max_row_offset_px(0);
  o.set_epipolar_slack_cols(0);
  return o;
}

Status ValidateTerrainMapOptions(const proto::TerrainMapOptions& o) {
  if (o.wavelet_levels() < 1 || o.wavelet_levels() > 4) return Status::Error("wavelet_levels must be in [1, 4] (thesis: 2)");
  if (!(o.wavelet_threshold() >= 0.0)) return Status::Error("wavelet_threshold must be >= 0 (thesis: 4)");
  if (o.level1_window() < 1 || (o.wavelet_levels() >= 2 && o.level2_window() < 1)) {
    return Status::Error("level1_window and level2_window must be >= 1 (thesis: 8 and 4)");
  }
  if (o.ground_patch_fractions_size() == 0 || o.ground_patch_fractions_size() % 4 != 0) {
    return Status::Error("ground_patch_fractions needs groups of four fractions x0, y0, x1, y1");
  }
  if (o.search_area_fractions_size() != 4) return Status::Error("search_area_fractions needs x0, y0, x1, y1");
  for (double f : o.ground_patch_fractions()) {
    if (!(f >= 0.0 && f <= 1.0)) return Status::Error("ground_patch_fractions must lie in [0, 1]");
  }
  for (double f : o.search_area_fractions()) {
    if (!(f >= 0.0 && f <= 1.0)) return Status::Error("search_area_fractions must lie in [0, 1]");
  }
  if (!IsPowerOfTwo(o.initial_step_px()) || !IsPowerOfTwo(o.final_step_px()) ||
      o.final_step_px() > o.initial_step_px() || o.initial_step_px() > 64) {
    return Status::Error("initial_step_px and final_step_px must be powers of two, final <= initial <= 64 "
                         "(thesis: 16 down to 4)");
  }
  if (o.min_peak_sharpness() > 0.0 && !o.subpixel()) {
    return Status::Error("min_peak_sharpness needs subpixel: the sharpness is the row fit's");
  }
  if (o.epipolar_refine_iterations() > 100) {
    return Status::Error("epipolar_refine_iterations above 100 is not sensible (the fit converges in a few)");
  }
  if (o.epipolar_refine_iterations() > 0 &&
      !(o.epipolar_refine_max_shift_px() > 0.0 && o.epipolar_refine_min_texture_along() >= 0.0 &&
        o.epipolar_refine_min_texture_along() <= 1.0)) {
    return Status::Error("epipolar_refine_iterations needs epipolar_refine_max_shift_px > 0 and "
                         "epipolar_refine_min_texture_along in [0, 1]");
  }
  if (o.interest_measure() == proto::INTEREST_MEASURE_UNSPECIFIED) return Status::Error("interest_measure must be set");
  if (!(o.interest_threshold() >= 0.0)) return Status::Error("interest_threshold must be >= 0");
  if (o.grow_disparity_radius_px() > 0.0 &&
      !(o.grow_correlation_threshold() >= -1.0 && o.grow_correlation_threshold() <= 1.0)) {
    return Status::Error("grow_correlation_threshold must be in [-1, 1]");
  }
  if (o.grow_shifted_window_px() > 0 && !(o.grow_disparity_radius_px() > 0.0 && o.grow_shifted_window_px() <= 5 &&
                                           o.grow_shifted_min_neighbours() <= 8)) {
    return Status::Error("grow_shifted_window_px needs grow_disparity_radius_px > 0, is at most 5, and "
                         "grow_shifted_min_neighbours at most 8");
  }
  if (o.correlation_window() < 3 || o.correlation_window() > 11 || o.correlation_window() % 2 == 0) {
    return Status::Error("correlation_window must be odd, in [3, 11] (thesis: 7)");
  }
  if (!(o.correlation_threshold() >= -1.0 && o.correlation_threshold() <= 1.0)) {
    return Status::Error("correlation_threshold must be in [-1, 1] (thesis: 0.80)");
  }
  if (o.epipolar_band_rows() > 32 || o.epipolar_slack_cols() > 64 || o.max_row_offset_px() > 64) {
    return Status::Error("epipolar band sizes above 32 rows / 64 columns are not sensible");
  }
  if (!(o.max_disparity_px() >= o.min_disparity_px()) || !(o.max_disparity_px() <= 1024)) {
    return Status::Error("need min_disparity_px <= max_disparity_px <= 1024");
  }
  if (!(o.left_right_tolerance_px() >= 0.0) || !(o.refine_disparity_radius_px() >= 0.0) ||
      !(o.danger_distance_m() >= 0.0) || !(o.uniqueness_margin() >= 0.0) || !(o.half_window_min_score() >= 0.0) ||
      !(o.half_window_min_score() <= 1.0) || !(o.min_peak_sharpness() >= 0.0) || !(o.consistency_radius_px() >= 0.0) ||
      !(o.consistency_radius_px() <= 64.0) || !(o.consistency_max_range_deviation() >= 0.0) ||
      !(o.consistency_isolated_radius_px() >= 0.0) || !(o.consistency_isolated_radius_px() <= 64.0) ||
      !(o.consistency_isolated_max_range_deviation() >= 0.0) || !(o.mesh_max_edge_m() >= 0.0) ||
      !(o.max_below_wheel_plane_m() >= 0.0) || !(o.max_below_wheel_plane_range_m() >= 0.0) ||
      !(o.ground_max_texture() >= 0.0) || !(o.grow_disparity_radius_px() >= 0.0) ||
      !(o.grow_disparity_radius_px() <= 64.0)) {
    return Status::Error("tolerances, radii, margins, scores and distances must be >= 0 (half_window_min_score <= 1, "
                         "consistency_radius_px and consistency_isolated_radius_px <= 64)");
  }
  if (o.max_below_wheel_plane_m() > 0.0 && !(o.max_below_wheel_plane_range_m() > 0.0)) {
    return Status::Error("max_below_wheel_plane_m needs max_below_wheel_plane_range_m > 0 (how far ahead the "
                         "ground is trusted to be near the wheels' plane)");
  }
  if (o.consistency_isolated_radius_px() > 0.0 &&
      !(o.consistency_radius_px() > 0.0 && o.consistency_isolated_radius_px() > o.consistency_radius_px())) {
    return Status::Error("consistency_isolated_radius_px needs consistency_radius_px > 0 and must exceed it (it "
                         "judges the points the radius finds too few neighbours for)");
  }
  return Status::Ok();
}

StatusOr<TerrainMapper> TerrainMapper::Create(const proto::TerrainMapOptions& options) {
  if (Status s = ValidateTerrainMapOptions(options); !s.ok()) return s;
  return TerrainMapper(options);
}

StatusOr<TerrainMap> TerrainMapper::Compute(const cv::Mat& left, const cv::Mat& right,
                                            const StereoGeometry& geometry, const DangerRule& danger) {
  TerrainMap map;
  if (Status s = Compute(left, right, geometry, danger, &map); !s.ok()) return s;
  return map;
}

Status TerrainMapper::Compute(const cv::Mat& left, const cv::Mat& right, const StereoGeometry& geometry,
                              const DangerRule& danger, TerrainMap* out) {

  if (left.empty() || right.empty()) return Status::Error("empty image");
  if (left.type() != CV_8UC1 || right.type() != CV_8UC1) {
    return Status::Error("images must be 8-bit single-channel (grey), got types " + std::to_string(left.type()) +
                         " and " + std::to_string(right.type()));
  }
  if (left.size() != right.size()) {
    return Status::Error("left and right differ in size: " + std::to_string(left.cols) + "x" +
                         std::to_string(left.rows) + " vs " + std::to_string(right.cols) + "x" +
                         std::to_string(right.rows));
  }
  const int min_side = std::max<int>(options_.correlation_window(), 1 << options_.wavelet_levels()) * 2;
  if (left.cols < min_side || left.rows < min_side) {
    return Status::Error("images of " + std::to_string(left.cols) + "x" + std::to_string(left.rows) +
                         " are smaller than the windows need (" + std::to_string(min_side) + " px a side)");
  }

  const auto t0 = Clock::now();
  Frame frame(this, left, right, geometry, danger, out);
  frame.ComputeTextures();
  frame.RunLevels();
  frame.Grow();
  frame.PlaceAndFilter();
  out->times.total_ms = Ms(t0, Clock::now());
  return Status::Ok();
}

TerrainMapper::Frame::Frame(TerrainMapper* mapper, const cv::Mat& left, const cv::Mat& right,
                            const StereoGeometry& geometry, const DangerRule& danger, TerrainMap* map)
    : m_(*mapper),
      options_(mapper->options_),
      left_(left),
      right_(right),
      geometry_(geometry),
      danger_(danger),
      map_(*map),
      area_(BoxFromFractions(options_.search_area_fractions().data(), left.cols, left.rows)),
      interesting_(mapper->interesting_),
      unmatched_(mapper->unmatched_),
      metric_(geometry.HasMetricScale()),
      rows_only_(geometry.RowsAreEpipolar() && options_.epipolar_band_rows() == 0 &&
                 options_.max_row_offset_px() == 0 && options_.epipolar_slack_cols() == 0),
      want_runner_up_(options_.uniqueness_margin() > 0.0),
      refine_unmatched_(options_.refine_unmatched_interesting()),
      grow_(options_.grow_disparity_radius_px() > 0.0),
      refine_epipolar_(options_.epipolar_refine_iterations() > 0),
      any_further_check_(options_.left_right_check() || options_.min_peak_sharpness() > 0.0 ||
                         options_.half_window_min_score() > 0.0 || refine_epipolar_),
      threshold_(options_.correlation_threshold()) {
  map_.width = left.cols;
  map_.height = left.rows;
  map_.points.clear();
  map_.levels.clear();
  map_.interesting_uv.clear();
  map_.times = TerrainStageTimes();
}

void TerrainMapper::Frame::ComputeTextures() {
  const auto t0 = Clock::now();
  // 3.1.1-3.1.2: wavelet of the left image (the only one the interest operator reads), signatures.
  ComputeHaarPyramid(left_, static_cast<int>(options_.wavelet_levels()), options_.wavelet_threshold(), &m_.pyramid_,
                     &m_.haar_scratch_);
  const HaarPyramid& pyramid = m_.pyramid_;
  const auto t1 = Clock::now();
  std::vector<int> windows{static_cast<int>(options_.level1_window()), static_cast<int>(options_.level2_window())};
  for (std::uint32_t l = 2; l < options_.wavelet_levels(); ++l) windows.push_back(std::max(1, windows.back() / 2));
  m_.field_.Reset(pyramid, windows);
  const TextureField& field = m_.field_;
  std::vector<PixelBox> ground_boxes;
  for (int i = 0; i + 3 < options_.ground_patch_fractions_size(); i += 4) {
    ground_boxes.push_back(BoxFromFractions(options_.ground_patch_fractions().data() + i, left_.cols, left_.rows));
  }
  const double max_texture =
      options_.ground_max_texture() > 0.0 ? options_.ground_max_texture() : std::numeric_limits<double>::infinity();
  map_.ground = options_.ground_median() ? MedianSignature(field, ground_boxes, 4, max_texture)
                                        : MeanSignature(field, ground_boxes, 4, max_texture);
  ground_by_row_.assign(
      static_cast<std::size_t>(left_.rows),
      {static_cast<float>(map_.ground.channel[0]), static_cast<float>(map_.ground.channel[1]),
       static_cast<float>(map_.ground.channel[2])});
  if (options_.ground_model() == proto::GROUND_ROW_MEDIAN) RowMedianGround(field, left_.cols, &ground_by_row_);
  const auto t2 = Clock::now();

  if (m_.matcher_) {
    m_.matcher_->Reset(left_, right_);
  } else {
    m_.matcher_.emplace(left_, right_, static_cast<int>(options_.correlation_window()));
  }
  matcher_ = &*m_.matcher_;
  const auto t3 = Clock::now();
  map_.times.wavelet_ms = Ms(t0, t1);
  map_.times.signature_ms = Ms(t1, t2);
  map_.times.correlation_ms = Ms(t2, t3);
}

}  // namespace rover
