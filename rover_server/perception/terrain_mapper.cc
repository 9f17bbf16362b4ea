#include "rover_server/perception/terrain_mapper.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>

#include <immintrin.h>

#include "rover_server/perception/epipolar_refinement.h"
#include "rover_server/perception/haar_wavelet.h"
#include "rover_server/perception/integer_rounding.h"
#include "rover_server/perception/ncc_matcher.h"
#include "rover_server/perception/shifted_window.h"
#include "rover_server/perception/texture_centroid.h"
#include "rover_server/perception/texture_signature.h"

namespace rover {

namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// At most this many rounds of growth (grow_disparity_radius_px), each of which lets matches
// spread one step further from the points the levels found: 32 steps of 4 px cross the widest
// rock a 256 px image holds.
constexpr int kMaxGrowRounds = 32;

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

// Calls f(u) for each u in [x0, x1) with row[u] == mark, in increasing order. Sixteen bytes at a
// time: at the coarse levels nearly every block holds no mark, and a byte-by-byte scan of the
// whole image five times a frame cost more than Level 16's correlation.
template <typename F>
void ForEachMarked(const unsigned char* row, int x0, int x1, unsigned char mark, F&& f) {
  const __m128i m = _mm_set1_epi8(static_cast<char>(mark));
  int u = x0;
  for (; u + 16 <= x1; u += 16) {
    unsigned bits = static_cast<unsigned>(
        _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(row + u)), m)));
    while (bits) {
      f(u + __builtin_ctz(bits));
      bits &= bits - 1;
    }
  }
  for (; u < x1; ++u) {
    if (row[u] == mark) f(u);
  }
}

// Appends candidate {u, v, parent disparity} and its packed u | v << 16. Member by member: a
// braced temporary went through the stack and its two 4-byte stores were reloaded as one 8-byte
// word, a store-forwarding stall per candidate.
template <typename Candidate>
inline __attribute__((always_inline)) void AppendCandidate(int u, int v, float parent, std::vector<Candidate>* out,
                                                           std::vector<std::uint32_t>* uv) {
  Candidate& c = out->emplace_back();
  c.u = u;
  c.v = v;
  c.parent_disparity = parent;
  uv->push_back(static_cast<std::uint32_t>(u) | (static_cast<std::uint32_t>(v) << 16));
}

// Appends every pixel of the box marked `mark` as a candidate {u, v, parent disparity}, in raster
// order, and its packed u | v << 16 to `uv`: the inheriting levels' tens of thousands. A function
// of its own, not inlined, so that its loop keeps its pointers and counters in registers; inside
// Compute they were spilled to the stack and reloaded for every candidate.
template <typename Candidate>
__attribute__((noinline)) void AppendMarked(const unsigned char* marks, const float* parents, int cols,
                                            const PixelBox& box, unsigned char mark, std::vector<Candidate>* out,
                                            std::vector<std::uint32_t>* uv) {
  for (int v = box.y0; v < box.y1; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * cols;
    ForEachMarked(marks + row, box.x0, box.x1, mark,
                  [&](int u) { AppendCandidate(u, v, parents[row + static_cast<std::size_t>(u)], out, uv); });
  }
}

// The refinement's scheduling (3.1.6): a pixel becomes a candidate of level `mark` with its
// parent's disparity, unless a level (this one included) has it already.
struct LevelScheduler {
  unsigned char* level_of;  // per pixel: the level that examines it, 0 if none yet
  float* parent_of;         // per pixel: its parent's disparity, read only where level_of is set
  int cols;
  PixelBox area;            // pixels outside it are never scheduled
  unsigned char mark;       // the level being scheduled

  // Without a branch (the compiler kept one for the plain form): neighbourhoods overlap
  // irregularly, so "already scheduled" is data-dependent (cachegrind's branch model counted
  // about one misprediction a point).
  void AtIndex(std::size_t i, float parent) const {
    const unsigned char old = level_of[i];
    const std::uint32_t keep = 0u - static_cast<std::uint32_t>(old != 0);  // all ones if scheduled
    level_of[i] = static_cast<unsigned char>(old | (mark & ~keep));
    std::uint32_t was, now;
    std::memcpy(&was, &parent_of[i], 4);
    std::memcpy(&now, &parent, 4);
    now = (was & keep) | (now & ~keep);
    std::memcpy(&parent_of[i], &now, 4);
  }
  void At(int u, int v, float parent) const {
    if (u < area.x0 || v < area.y0 || u >= area.x1 || v >= area.y1) return;
    AtIndex(static_cast<std::size_t>(v) * cols + u, parent);
  }
  // The pixels at multiples of `half` out to +-reach around (u, v), a pixel already examined.
  void Around(int u, int v, int reach, int half, float parent) const {
    if (u - reach >= area.x0 && v - reach >= area.y0 && u + reach < area.x1 && v + reach < area.y1) {
      // The whole neighbourhood inside the area (nearly every point): At() without its bounds
      // tests, a few percent of a dense map.
      const std::size_t centre = static_cast<std::size_t>(v) * cols + static_cast<std::size_t>(u);
      if (reach == half) {
        // The prose's (step)^2: the eight neighbours at +-half, unrolled (the centre is examined
        // already).
        const std::ptrdiff_t dy = static_cast<std::ptrdiff_t>(half) * cols, dx = half;
        for (const std::ptrdiff_t o : {-dy - dx, -dy, -dy + dx, -dx, dx, dy - dx, dy, dy + dx}) AtIndex(centre + o, parent);
      } else {
        for (int dy = -reach; dy <= reach; dy += half) {
          const std::size_t row = static_cast<std::size_t>(v + dy) * cols;
          for (int dx = -reach; dx <= reach; dx += half) AtIndex(row + static_cast<std::size_t>(u + dx), parent);
        }
      }
      return;
    }
    for (int dy = -reach; dy <= reach; dy += half) {
      for (int dx = -reach; dx <= reach; dx += half) At(u + dx, v + dy, parent);
    }
  }
};

// A point's 3-D position and range sigma from its match; nothing without metric scale.
inline __attribute__((always_inline)) void TriangulatePoint(const StereoGeometry& geometry, bool metric,
                                                            TerrainPoint* p) {
  p->has_xyz = metric && geometry.Triangulate(p->u, p->v, p->u_right, p->v_right, &p->p_left_m, &p->range_sigma_m);
}

// The pass after a level's correlation over its new points: each triangulated (with metric
// scale), counted when dangerous and, below the last level, its neighbourhood scheduled for the
// next. Returns how many were dangerous. A function of its own, not inlined: inside Compute its
// loop's values were spilled to the stack.
__attribute__((noinline)) int TriangulateAndSchedule(TerrainPoint* begin, TerrainPoint* end, const StereoGeometry& geometry,
                                                     bool metric, const DangerRule& danger, bool last, int reach,
                                                     int half, const LevelScheduler& scheduler) {
  const bool metric_danger = danger.min_disparity_px <= 0.0 && danger.max_range_m > 0.0;
  // Without metric scale nothing is triangulated, and when every point is dangerous the last
  // level schedules nothing: the loop would only reread the level's points (2.7 MB at Level 1 on
  // the cones) to count them.
  if (!metric && last && !metric_danger && !(danger.min_disparity_px > 0.0)) return static_cast<int>(end - begin);
  int dangerous_count = 0;
  for (TerrainPoint* p = begin; p != end; ++p) {
    TriangulatePoint(geometry, metric, p);
    const bool dangerous = metric_danger ? (p->has_xyz && p->p_left_m.norm() < danger.max_range_m)
                           : danger.min_disparity_px > 0.0 ? p->disparity() >= danger.min_disparity_px
                                                          : true;
    if (!dangerous) continue;
    ++dangerous_count;
    if (!last) scheduler.Around(static_cast<int>(p->u), static_cast<int>(p->v), reach, half, p->disparity());
  }
  return dangerous_count;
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

inline __attribute__((always_inline)) bool TerrainMapper::IsInteresting(const float s[kHaarChannels],
                                                                        const float g[kHaarChannels]) const {
  auto difference = [&](int c) {
    return options_.interest_excess_only() ? std::max(0.0f, s[c] - g[c]) : std::abs(s[c] - g[c]);
  };
  const float d0 = difference(0), d1 = difference(1), d2 = difference(2);
  const float threshold = static_cast<float>(options_.interest_threshold());
  switch (options_.interest_measure()) {
    case proto::INTEREST_L2: return d0 * d0 + d1 * d1 + d2 * d2 > threshold * threshold;
    case proto::INTEREST_MAX: return std::max(d0, std::max(d1, d2)) > threshold;
    default: return d0 + d1 + d2 > threshold;
  }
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
  TerrainMap& map = *out;
  map.width = left.cols;
  map.height = left.rows;
  map.points.clear();
  map.levels.clear();
  map.interesting_uv.clear();
  map.times = TerrainStageTimes();

  // 3.1.1-3.1.2: wavelet of the left image (the only one the interest operator reads), signatures.
  ComputeHaarPyramid(left, static_cast<int>(options_.wavelet_levels()), options_.wavelet_threshold(), &pyramid_,
                     &haar_scratch_);
  const HaarPyramid& pyramid = pyramid_;
  const auto t1 = Clock::now();
  std::vector<int> windows{static_cast<int>(options_.level1_window()), static_cast<int>(options_.level2_window())};
  for (std::uint32_t l = 2; l < options_.wavelet_levels(); ++l) windows.push_back(std::max(1, windows.back() / 2));
  field_.Reset(pyramid, windows);
  const TextureField& field = field_;
  std::vector<PixelBox> ground_boxes;
  for (int i = 0; i + 3 < options_.ground_patch_fractions_size(); i += 4) {
    ground_boxes.push_back(BoxFromFractions(options_.ground_patch_fractions().data() + i, left.cols, left.rows));
  }
  const double max_texture =
      options_.ground_max_texture() > 0.0 ? options_.ground_max_texture() : std::numeric_limits<double>::infinity();
  map.ground = options_.ground_median() ? MedianSignature(field, ground_boxes, 4, max_texture)
                                        : MeanSignature(field, ground_boxes, 4, max_texture);
  // The ground each row is compared with: the thesis's one signature for every row, or the row
  // median when asked for.
  std::vector<std::array<float, kHaarChannels>> ground_by_row(
      static_cast<std::size_t>(left.rows),
      {static_cast<float>(map.ground.channel[0]), static_cast<float>(map.ground.channel[1]),
       static_cast<float>(map.ground.channel[2])});
  if (options_.ground_model() == proto::GROUND_ROW_MEDIAN) RowMedianGround(field, left.cols, &ground_by_row);
  const auto t2 = Clock::now();

  if (matcher_) {
    matcher_->Reset(left, right);
  } else {
    matcher_.emplace(left, right, static_cast<int>(options_.correlation_window()));
  }
  NccMatcher& matcher = *matcher_;
  const auto t3 = Clock::now();
  map.times.wavelet_ms = Ms(t0, t1);
  map.times.signature_ms = Ms(t1, t2);
  map.times.correlation_ms = Ms(t2, t3);

  const PixelBox area = BoxFromFractions(options_.search_area_fractions().data(), left.cols, left.rows);
  // Per pixel: the level (1-based) that examined it, 0 if none yet, and the disparity of the
  // point whose refinement scheduled it. Candidates of a level are read back in raster order,
  // which keeps memory access local and lets dense rows be matched as runs.
  const std::size_t pixels = static_cast<std::size_t>(left.cols) * left.rows;
  level_of_.assign(pixels, 0);
  // Read only where level_of_ marks a pixel scheduled, which writes it too: no clearing needed.
  parent_disparity_.resize(pixels);
  int level_index = 1;  // the level being scheduled: candidates of level k carry level_of_ == k
  // The arrays through raw pointers: a byte store may alias anything, so through the members
  // every scheduled pixel reloaded both vectors' data pointers.
  LevelScheduler scheduler{level_of_.data(), parent_disparity_.data(), left.cols, area,
                           static_cast<unsigned char>(level_index)};

  const int cache_width = (left.cols + 1) / 2;
  const std::size_t cache_cells = static_cast<std::size_t>(cache_width) * ((left.rows + 1) / 2);
  if (signature_stamp_.size() != cache_cells || ++frame_ == 0) {
    signature_cache_.assign(cache_cells, {});
    signature_stamp_.assign(cache_cells, 0);
    frame_ = 1;
  }
  int step = static_cast<int>(options_.initial_step_px());
  // The interest operator, applied as each candidate is found: on interesting ones, a candidate
  // for correlation.
  std::vector<Candidate>& interesting = interesting_;
  int examined = 0;
  bool test_interest = true;  // false at levels the option inherit_interest_below_step_px covers
  // A candidate for correlation.
  auto add_candidate = [&](int u, int v, float parent) __attribute__((always_inline)) {
    AppendCandidate(u, v, parent, &interesting, &map.interesting_uv);
  };
  auto consider = [&](int u, int v, float parent) {
    ++examined;
    if (!test_interest) {
      add_candidate(u, v, parent);
      return;
    }
    const std::size_t cell = static_cast<std::size_t>(v >> 1) * cache_width + (u >> 1);
    float* signature = signature_cache_[cell].data();
    if (signature_stamp_[cell] != frame_) {
      field.AtFloat(u, v, signature);
      signature_stamp_[cell] = frame_;
    }
    if (IsInteresting(signature, ground_by_row[v].data())) add_candidate(u, v, parent);
  };
  interesting.clear();
  auto ti = Clock::now();
  for (int v = area.y0 + step / 2; v < area.y1; v += step) {
    for (int u = area.x0 + step / 2; u < area.x1; u += step) {
      level_of_[static_cast<std::size_t>(v) * left.cols + u] = 1;
      consider(u, v, std::nanf(""));
    }
  }
  map.points.reserve(static_cast<std::size_t>(examined) * 4);

  // A geometry without metric scale triangulates nothing: no call per point to learn that.
  const bool metric = geometry.HasMetricScale();
  auto triangulate = [&](TerrainPoint& p) { TriangulatePoint(geometry, metric, &p); };
  // Moves a point by (dx, dy) in both images, its disparity kept (its 3-D point is then stale).
  auto move_point = [](TerrainPoint& p, float dx, float dy) {
    p.u += dx;
    p.v += dy;
    p.u_right += dx;
    p.v_right += dy;
  };
  const bool rows_only = geometry.RowsAreEpipolar() && options_.epipolar_band_rows() == 0 &&
                         options_.max_row_offset_px() == 0 && options_.epipolar_slack_cols() == 0;
  const bool want_runner_up = options_.uniqueness_margin() > 0.0;
  std::vector<NccMatch>& run_matches = run_matches_;
  std::vector<int>&run_u = run_u_, &run_lo = run_lo_, &run_hi = run_hi_;
  auto disparity_range = [&](const Candidate& c, double* lo, double* hi) {
    *lo = options_.min_disparity_px();
    *hi = options_.max_disparity_px();
    if (options_.refine_disparity_radius_px() > 0.0 && !std::isnan(c.parent_disparity)) {
      *lo = std::max(*lo, c.parent_disparity - options_.refine_disparity_radius_px());
      *hi = std::min(*hi, c.parent_disparity + options_.refine_disparity_radius_px());
    }
  };
  // Accepted matches become the map's points straight away (triangulated in the next pass).
  const bool refine_unmatched = options_.refine_unmatched_interesting();
  std::vector<Candidate>& unmatched = unmatched_;
  const bool grow = options_.grow_disparity_radius_px() > 0.0;
  const bool refine_epipolar = options_.epipolar_refine_iterations() > 0;
  // The checks after the score and its runner-up, in order; each is off unless its option asks
  // (the rectified presets ask for none: one flag per match then, not four option reads).
  auto further_checks = [&](const Candidate& c, const NccMatch& match, float* u_right, float* v_right) {
    bool ok = true;
    if (options_.left_right_check()) {
      // The reverse search covers the whole disparity range: an occluded point's best match
      // matches back to some other pixel, which is what the check is for.
      SearchBand back;
      back.line = geometry.LeftLineFor(match.u, match.v);
      back.u_min = match.u + options_.min_disparity_px();
      back.u_max = match.u + options_.max_disparity_px();
      back.band_rows = static_cast<int>(options_.epipolar_band_rows());
      back.slack_cols = static_cast<int>(options_.epipolar_slack_cols());
      back.max_row_offset = static_cast<int>(options_.max_row_offset_px());
      const NccMatch reverse = matcher.Match(NccMatcher::kRight, match.u, match.v, back, false);
      ok = reverse.found && std::abs(reverse.u - c.u) <= options_.left_right_tolerance_px() &&
           std::abs(reverse.v - c.v) <= options_.left_right_tolerance_px();
    }
    if (ok && options_.min_peak_sharpness() > 0.0) ok = match.sharpness >= options_.min_peak_sharpness();
    if (ok && options_.half_window_min_score() > 0.0) {
      const int h = matcher.half();
      const float need = static_cast<float>(options_.half_window_min_score());
      // A flat half (score -2) says nothing about the match and does not veto it; a half with
      // texture that does not match at this offset does.
      auto half_agrees = [&](int x0, int y0, int x1, int y1) {
        const float score = matcher.SubWindowScore(NccMatcher::kLeft, c.u, c.v, match.u, match.v, x0, y0, x1, y1);
        return score == -2.0f || score >= need;
      };
      ok = half_agrees(-h, -h, 0, h) && half_agrees(0, -h, h, h) && half_agrees(-h, -h, h, 0) && half_agrees(-h, 0, h, h);
    }
    if (ok && refine_epipolar) ok = RefineMatchForOptions(options_, left, right, c.u, c.v, geometry, u_right, v_right);
    return ok;
  };
  const bool any_further_check = options_.left_right_check() || options_.min_peak_sharpness() > 0.0 ||
                                 options_.half_window_min_score() > 0.0 || refine_epipolar;
  auto accept = [&](const Candidate& c, const NccMatch& match, double threshold) __attribute__((always_inline)) {
    bool ok = match.found && match.score >= threshold;
    if (ok && want_runner_up) ok = match.score - match.runner_up >= options_.uniqueness_margin();
    float u_right = match.u_sub, v_right = match.v_sub;
    if (ok && any_further_check) ok = further_checks(c, match, &u_right, &v_right);
    if (!ok) {
      if (refine_unmatched || grow) unmatched.push_back(c);
      return false;
    }
    TerrainPoint& p = map.points.emplace_back();
    p.u = static_cast<float>(c.u);
    p.v = static_cast<float>(c.v);
    p.u_right = u_right;
    p.v_right = v_right;
    p.score = match.score;
    p.step_px = static_cast<std::uint8_t>(step);
    return true;
  };
  const double threshold = options_.correlation_threshold();
  // The search of one candidate through Match(): the epipolar band over the geometry's column
  // range for the whole disparity range or, when `near` is set, only column offsets u1 - u2 in
  // [d_lo, d_hi].
  auto search = [&](const Candidate& c, bool near, double d_lo, double d_hi) {
    SearchBand band;
    geometry.RightSearchFor(c.u, c.v, options_.min_disparity_px(), options_.max_disparity_px(), &band.line,
                            &band.u_min, &band.u_max);
    if (near) {
      band.u_min = std::max(band.u_min, c.u - d_hi);
      band.u_max = std::min(band.u_max, c.u - d_lo);
    }
    band.band_rows = static_cast<int>(options_.epipolar_band_rows());
    band.slack_cols = static_cast<int>(options_.epipolar_slack_cols());
    band.max_row_offset = static_cast<int>(options_.max_row_offset_px());
    return matcher.Match(NccMatcher::kLeft, c.u, c.v, band, options_.subpixel(), want_runner_up);
  };

  // Each level runs in passes (interest, correlation, triangulation and refinement) so the stage
  // times cost a few clock reads per level, not per point.
  int last_step = step;  // the step of the last level correlated, whose failures `unmatched` holds
  for (;;) {
    last_step = step;
    TerrainLevelStats stats;
    stats.step_px = step;
    stats.examined = examined;
    stats.interesting = static_cast<int>(interesting.size());
    const bool last = step <= static_cast<int>(options_.final_step_px());
    const auto tc = Clock::now();

    const std::size_t level_begin = map.points.size();
    unmatched.clear();
    // Near-parent searches of a rectified pair go through the run path at every refined level:
    // for a handful of disparities its fixed cost is a fraction of Match()'s (the same scores and
    // runner-up on a single row; only exact ties may resolve to the other disparity).
    const bool near_parent = options_.refine_disparity_radius_px() > 0.0 && level_index > 1;
    if (rows_only && (step <= 2 || near_parent)) {
      // Dense levels of a rectified pair: nearby points of a row share column products. A run
      // tolerates small gaps (pixels examined at earlier levels) and a bounded disparity union.
      const double radius = options_.refine_disparity_radius_px();
      // Near-parent searches share a run while their union fits one vector of eight disparities
      // (sixteen for wider radii); full-range searches always share.
      const int own = static_cast<int>(2 * radius) + 1;
      const int max_union = radius > 0.0 ? (own <= 8 ? 8 : std::max(16, own)) : 1 << 20;
      constexpr int kMaxGap = 4;
      constexpr int kMaxRunColumns = 128;  // keeps a run's table of column sums in cache
      // A run is formed as its points are read, in raster order: its columns and integer
      // disparity ranges side by side in arrays of kMaxRunColumns (a run's columns are distinct
      // and span fewer than that), and it ends at the first point that cannot join it.
      if (run_u.size() < static_cast<std::size_t>(kMaxRunColumns)) {
        run_u.resize(kMaxRunColumns);
        run_lo.resize(kMaxRunColumns);
        run_hi.resize(kMaxRunColumns);
      }
      if (run_matches.size() < static_cast<std::size_t>(kMaxRunColumns)) run_matches.resize(kMaxRunColumns);
      const bool subpixel = options_.subpixel();
      const Candidate* const candidates = interesting.data();
      const std::size_t count = interesting.size();
      int n = 0;  // the run so far: candidates[k - n, k)
      int run_d_lo = 0, run_d_hi = 0;
      auto match_run = [&](std::size_t end) {
        const Candidate* run = candidates + (end - n);
        matcher.MatchRowRun(run[0].v, run_u.data(), n, run_d_lo, run_d_hi, run_lo.data(), run_hi.data(), subpixel,
                            want_runner_up, run_matches.data());
        for (int q = 0; q < n; ++q) accept(run[q], run_matches[q], threshold);
      };
      for (std::size_t k = 0; k < count; ++k) {
        const Candidate& c = candidates[k];
        double lo_d, hi_d;
        disparity_range(c, &lo_d, &hi_d);
        const int lo = CeilToInt(lo_d), hi = FloorToInt(hi_d);
        if (n > 0) {
          const Candidate& previous = candidates[k - 1];
          const bool joins = c.v == previous.v && c.u - previous.u <= kMaxGap && c.u - run_u[0] < kMaxRunColumns &&
                             std::max(run_d_hi, hi) - std::min(run_d_lo, lo) + 1 <= max_union;
          if (joins) {
            run_d_lo = std::min(run_d_lo, lo);
            run_d_hi = std::max(run_d_hi, hi);
          } else {
            match_run(k);
            n = 0;
          }
        }
        if (n == 0) {
          run_d_lo = lo;
          run_d_hi = hi;
        }
        run_u[n] = c.u;
        run_lo[n] = lo;
        run_hi[n] = hi;
        ++n;
      }
      if (n > 0) match_run(count);
    } else {
      for (const Candidate& c : interesting) {
        // Near the parent's match when refine_disparity_radius_px asks: its column offset, +- the
        // radius; otherwise the whole range.
        double d_lo, d_hi;
        disparity_range(c, &d_lo, &d_hi);
        const bool near = options_.refine_disparity_radius_px() > 0.0 && !std::isnan(c.parent_disparity);
        accept(c, search(c, near, d_lo, d_hi), threshold);
      }
    }
    stats.matched = static_cast<int>(map.points.size() - level_begin);
    const auto tt = Clock::now();

    ++level_index;
    scheduler.mark = static_cast<unsigned char>(level_index);
    const int half = step / 2;
    // 3.1.6: search around the point at half the step, over (step)^2 (the prose) or out to
    // +- step (the pseudo-code).
    const int reach = options_.refine_full_step_reach() ? step : half;
    stats.dangerous = TriangulateAndSchedule(map.points.data() + level_begin, map.points.data() + map.points.size(),
                                             geometry, metric, danger, last, reach, half, scheduler);
    // Interesting points without a match have no depth to call them safe: with the option they
    // are refined as if dangerous, their children searching the whole range.
    const bool refine_blind = refine_unmatched && !last && !unmatched.empty();
    if (refine_blind) {
      for (const Candidate& c : unmatched) scheduler.Around(c.u, c.v, reach, half, std::nanf(""));
    }
    const auto te = Clock::now();
    map.times.interest_ms += Ms(ti, tc);
    map.times.correlation_ms += Ms(tc, tt);
    map.times.triangulation_ms += Ms(tt, te);
    map.levels.push_back(stats);
    if (last || (stats.dangerous == 0 && !refine_blind)) break;
    // The next level's candidates, read back in raster order, through the interest operator.
    ti = Clock::now();
    step /= 2;
    test_interest = step >= static_cast<int>(options_.inherit_interest_below_step_px());
    examined = 0;
    interesting.clear();
    const unsigned char mark = static_cast<unsigned char>(level_index);
    if (test_interest) {
      for (int v = area.y0; v < area.y1; ++v) {
        const std::size_t row_start = static_cast<std::size_t>(v) * left.cols;
        const float* parents = parent_disparity_.data() + row_start;
        ForEachMarked(level_of_.data() + row_start, area.x0, area.x1, mark,
                      [&](int u) { consider(u, v, parents[u]); });
      }
    } else {
      // Levels that inherit interest take every candidate (add_candidate's work, without
      // consider()'s call).
      AppendMarked(level_of_.data(), parent_disparity_.data(), left.cols, area, mark, &interesting,
                   &map.interesting_uv);
      examined = static_cast<int>(interesting.size());
    }
    if (examined == 0) break;
  }
  if (grow && !unmatched.empty()) {
    const int step = last_step;
    const auto tg = Clock::now();
    const std::size_t grow_begin = map.points.size();
    const double radius = options_.grow_disparity_radius_px();
    const double grow_threshold = options_.grow_correlation_threshold();
    // Every point so far sits on the last level's lattice (refinement moves by multiples of the
    // step), so a candidate's matched neighbours are at +- step.
    point_index_.assign(pixels, -1);
    for (std::size_t k = 0; k < map.points.size(); ++k) {
      const TerrainPoint& p = map.points[k];
      point_index_[static_cast<std::size_t>(p.v) * left.cols + static_cast<std::size_t>(p.u)] = static_cast<int>(k);
    }
    // A failed candidate is tried again only once it has more matched neighbours than when it
    // last failed, so each round costs a search per candidate on the frontier, not per failure.
    std::vector<Candidate>& pending = grow_pending_;
    std::vector<int>& tried_with = grow_tried_with_;
    pending.assign(unmatched.begin(), unmatched.end());
    tried_with.assign(pending.size(), 0);
    float around[8];
    // grow_shifted_window_px: the best of the eight off-centre windows, its disparity given to
    // the candidate's pixel when the pixel sides with it (shifted_window.h).
    const int shift = static_cast<int>(options_.grow_shifted_window_px());
    auto accept_shifted = [&](const Candidate& c, double d_lo, double d_hi, double threshold) {
      const int h = matcher.half();
      NccMatch best;
      Candidate best_c = c;
      for (const auto& o : ShiftedWindowOffsets(shift)) {
        Candidate s = c;
        s.u += o[0];
        s.v += o[1];
        if (s.u < h || s.v < h || s.u >= left.cols - h || s.v >= left.rows - h) continue;
        const NccMatch m = search(s, true, d_lo, d_hi);
        if (m.found && (!best.found || m.score > best.score)) {
          best = m;
          best_c = s;
        }
      }
      if (!best.found || !PixelSidesWithShift(left, c.u, c.v, best_c.u - c.u, best_c.v - c.v, h) ||
          !accept(best_c, best, threshold)) {
        return false;
      }
      move_point(map.points.back(), static_cast<float>(c.u - best_c.u), static_cast<float>(c.v - best_c.v));
      return true;
    };
    for (int round = 0; round < kMaxGrowRounds && !pending.empty(); ++round) {
      const std::size_t before = map.points.size();
      std::size_t kept = 0;
      for (std::size_t i = 0; i < pending.size(); ++i) {
        const Candidate& c = pending[i];
        int n = 0;
        for (int dy = -step; dy <= step; dy += step) {
          for (int dx = -step; dx <= step; dx += step) {
            const int x = c.u + dx, y = c.v + dy;
            if ((dx == 0 && dy == 0) || x < 0 || y < 0 || x >= left.cols || y >= left.rows) continue;
            const int k = point_index_[static_cast<std::size_t>(y) * left.cols + x];
            if (k >= 0) around[n++] = map.points[static_cast<std::size_t>(k)].disparity();
          }
        }
        bool matched = false;
        if (n > tried_with[i]) {
          tried_with[i] = n;
          std::nth_element(around, around + n / 2, around + n);
          const double d = around[n / 2];
          matched = accept(c, search(c, true, d - radius, d + radius), grow_threshold);
          if (!matched && shift > 0 && n >= static_cast<int>(options_.grow_shifted_min_neighbours())) {
            matched = accept_shifted(c, d - radius, d + radius, grow_threshold);
          }
        }
        if (matched) {
          TerrainPoint& p = map.points.back();
          p.step_px = static_cast<std::uint8_t>(step);
          triangulate(p);
          point_index_[static_cast<std::size_t>(c.v) * left.cols + c.u] = static_cast<int>(map.points.size() - 1);
        } else {
          pending[kept] = c;
          tried_with[kept] = tried_with[i];
          ++kept;
        }
      }
      pending.resize(kept);
      tried_with.resize(kept);
      if (map.points.size() == before) break;
    }
    unmatched.clear();  // accept() listed every failed attempt there
    map.levels.back().grown = static_cast<int>(map.points.size() - grow_begin);
    map.times.correlation_ms += Ms(tg, Clock::now());
  }
  if (options_.place_at_texture_centroid()) {
    // After the refinement and the growth, which both work on the grid.
    const auto tp = Clock::now();
    for (TerrainPoint& p : map.points) {
      float du, dv;
      if (options_.texture_centroid_along_epipolar()) {
        Eigen::Vector2d on_curve, t;
        if (!geometry.RightCurveNear(p.u, p.v, p.u_right, p.v_right, &on_curve, &t) ||
            !TextureCentroidOffsetAlong(left, static_cast<int>(p.u), static_cast<int>(p.v), matcher.half(), t.x(), t.y(),
                                        &du, &dv)) {
          continue;
        }
      } else if (!TextureCentroidOffset(left, static_cast<int>(p.u), static_cast<int>(p.v), matcher.half(), &du, &dv)) {
        continue;
      }
      move_point(p, du, dv);
      triangulate(p);
    }
    map.times.triangulation_ms += Ms(tp, Clock::now());
  }
  Eigen::Isometry3d T_rover_left;
  if (options_.max_below_wheel_plane_m() > 0.0 && geometry.LeftCameraMount(&T_rover_left)) {
    // Before the consistency filter, so that no point below the ground vouches for another.
    DropPointsBelowWheelPlane(T_rover_left, options_.max_below_wheel_plane_m(),
                              options_.max_below_wheel_plane_range_m(), &map);
  }
  if (options_.consistency_radius_px() > 0.0) {
    ConsistencyRule rule;
    rule.radius_px = options_.consistency_radius_px();
    rule.max_deviation = options_.consistency_max_range_deviation();
    rule.min_support = static_cast<int>(options_.consistency_min_support());
    rule.isolated_radius_px = options_.consistency_isolated_radius_px();
    rule.isolated_max_deviation = options_.consistency_isolated_max_range_deviation();
    DropInconsistentPoints(rule, &map);
  }
  map.times.total_ms = Ms(t0, Clock::now());
  return Status::Ok();
}

void DropPointsBelowWheelPlane(const Eigen::Isometry3d& T_rover_left, double margin_m, double range_m,
                               TerrainMap* map) {
  const Eigen::Isometry3f T = T_rover_left.cast<float>();
  const float floor_z = -static_cast<float>(margin_m), reach2 = static_cast<float>(range_m * range_m);
  std::size_t kept = 0;
  for (const TerrainPoint& p : map->points) {
    const bool below = p.has_xyz && p.p_left_m.squaredNorm() <= reach2 && (T * p.p_left_m).z() < floor_z;
    if (!below) map->points[kept++] = p;
  }
  map->points.resize(kept);
}

void DropInconsistentPoints(const ConsistencyRule& rule, TerrainMap* map) {
  // Range where the geometry is metric, else disparity (its reciprocal up to scale): a relative
  // deviation means about the same in either.
  auto depth = [](const TerrainPoint& p) { return p.has_xyz ? p.p_left_m.norm() : p.disparity(); };
  const int width = map->width, height = map->height;
  std::vector<int> point_at(static_cast<std::size_t>(width) * height, -1);
  for (std::size_t i = 0; i < map->points.size(); ++i) {
    const TerrainPoint& p = map->points[i];
    point_at[static_cast<std::size_t>(p.v) * width + static_cast<std::size_t>(p.u)] = static_cast<int>(i);
  }
  std::vector<unsigned char> keep(map->points.size(), 1);
  std::vector<float> around;
  // The depths of the other points within radius_px of point i, into `around`.
  auto gather = [&](std::size_t i, double radius_px) {
    const TerrainPoint& p = map->points[i];
    const int u = static_cast<int>(p.u), v = static_cast<int>(p.v), radius = static_cast<int>(radius_px);
    const double r2 = radius_px * radius_px;
    around.clear();
    for (int y = std::max(0, v - radius); y <= std::min(height - 1, v + radius); ++y) {
      for (int x = std::max(0, u - radius); x <= std::min(width - 1, u + radius); ++x) {
        const int j = point_at[static_cast<std::size_t>(y) * width + x];
        if (j < 0 || j == static_cast<int>(i) || (x - u) * (x - u) + (y - v) * (y - v) > r2) continue;
        around.push_back(depth(map->points[j]));
      }
    }
  };
  // How many of `around` lie within `deviation` of depth `own`.
  auto support_for = [&](double own, double deviation) {
    int support = 0;
    for (float d : around) support += std::abs(d - own) <= deviation * std::abs(own);
    return support;
  };
  for (std::size_t i = 0; i < map->points.size(); ++i) {
    const double own = depth(map->points[i]);
    gather(i, rule.radius_px);
    if (around.size() < 2) {
      if (rule.isolated_radius_px > 0.0) {
        gather(i, rule.isolated_radius_px);
        if (!around.empty() && support_for(own, rule.isolated_max_deviation) == 0) keep[i] = 0;
      }
      continue;
    }
    // Kept, whatever the median says, when enough neighbours lie at about its depth: a point on
    // a rock's outline, whose neighbours are half soil, keeps the company of the rock's points;
    // an isolated mismatch has none.
    if (rule.min_support > 0 && support_for(own, rule.max_deviation) >= rule.min_support) continue;
    std::nth_element(around.begin(), around.begin() + static_cast<std::ptrdiff_t>(around.size() / 2), around.end());
    const double median = around[around.size() / 2];
    if (std::abs(own - median) > rule.max_deviation * std::abs(median)) keep[i] = 0;
  }
  // Judged against the unfiltered map (so the order of points does not matter), then dropped.
  std::size_t out = 0;
  for (std::size_t i = 0; i < map->points.size(); ++i) {
    if (keep[i]) map->points[out++] = map->points[i];
  }
  map->points.resize(out);
}

}  // namespace rover
