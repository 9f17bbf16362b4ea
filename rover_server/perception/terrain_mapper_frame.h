#pragma once

// One TerrainMapper::Compute call, stage by stage: the textures, the levels of refinement, the
// growth and the filters, each a method of TerrainMapper::Frame over the frame's shared state.
// Internal to rover_perception; the per-candidate steps are inline here so that every stage's
// loop keeps them in registers.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include <immintrin.h>

#include <opencv2/core/mat.hpp>

#include "rover_server/perception/ncc_matcher.h"
#include "rover_server/perception/terrain_mapper.h"

namespace rover {
namespace terrain_mapper_internal {

using Clock = std::chrono::steady_clock;

inline double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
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
        for (const std::ptrdiff_t o : {-dy - dx, -dy, -dy + dx, -dx, dx, dy - dx, dy, dy + dx}) {
          AtIndex(centre + o, parent);
        }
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

// Moves a point by (dx, dy) in both images, its disparity kept (its 3-D point is then stale).
inline void MovePoint(float dx, float dy, TerrainPoint* p) {
  p->u += dx;
  p->v += dy;
  p->u_right += dx;
  p->v_right += dy;
}

}  // namespace terrain_mapper_internal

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

class TerrainMapper::Frame {
 public:
  // Clears `map` and sizes it to the pair; the inputs are checked by Compute.
  Frame(TerrainMapper* mapper, const cv::Mat& left, const cv::Mat& right, const StereoGeometry& geometry,
        const DangerRule& danger, TerrainMap* map);

  // 3.1.1-3.1.2 (terrain_mapper.cc): the wavelet of the left image, the texture signatures, the
  // ground's signature and the matcher's window statistics.
  void ComputeTextures();
  // 3.1.3-3.1.6 (terrain_mapper_levels.cc): interest points on the coarse grid, correlation,
  // triangulation, and refinement around dangerous points down to the final step.
  void RunLevels();
  // grow_disparity_radius_px (terrain_mapper_growth.cc): the last level's unmatched candidates
  // searched near their matched neighbours' disparity, round after round.
  void Grow();
  // terrain_mapper_filters.cc: texture-centroid placement, then the points below the wheels'
  // plane and the inconsistent ones dropped, as the options ask.
  void PlaceAndFilter();

 private:
  using Candidate = TerrainMapper::Candidate;

  // The levels' steps (terrain_mapper_levels.cc).
  void SeedFirstLevel();
  // Correlates the level's candidates: as row runs on the dense levels of a rectified pair,
  // one Match() each otherwise.
  void CorrelateLevel();
  void CorrelateRowRuns();
  // Reads the next level's candidates back in raster order, through the interest operator.
  void ReadNextLevel();
  bool FurtherChecks(const Candidate& c, const NccMatch& match, float* u_right, float* v_right) const;
  // The best of the eight off-centre windows (grow_shifted_window_px), accepted for c's pixel
  // when the pixel sides with it (terrain_mapper_growth.cc).
  bool AcceptShifted(const Candidate& c, int shift, double d_lo, double d_hi, double threshold);
  void PlaceAtTextureCentroids();

  // A candidate for correlation.
  inline __attribute__((always_inline)) void AddCandidate(int u, int v, float parent) {
    terrain_mapper_internal::AppendCandidate(u, v, parent, &interesting_, &map_.interesting_uv);
  }
  // The interest operator, applied as each candidate is found: on interesting ones, a candidate
  // for correlation.
  inline void Consider(int u, int v, float parent) {
    ++examined_;
    if (!test_interest_) {
      AddCandidate(u, v, parent);
      return;
    }
    const std::size_t cell = static_cast<std::size_t>(v >> 1) * cache_width_ + (u >> 1);
    float* signature = m_.signature_cache_[cell].data();
    if (m_.signature_stamp_[cell] != m_.frame_) {
      m_.field_.AtFloat(u, v, signature);
      m_.signature_stamp_[cell] = m_.frame_;
    }
    if (m_.IsInteresting(signature, ground_by_row_[v].data())) AddCandidate(u, v, parent);
  }
  void DisparityRange(const Candidate& c, double* lo, double* hi) const {
    *lo = options_.min_disparity_px();
    *hi = options_.max_disparity_px();
    if (options_.refine_disparity_radius_px() > 0.0 && !std::isnan(c.parent_disparity)) {
      *lo = std::max(*lo, c.parent_disparity - options_.refine_disparity_radius_px());
      *hi = std::min(*hi, c.parent_disparity + options_.refine_disparity_radius_px());
    }
  }
  // Accepted matches become the map's points straight away (triangulated in the next pass);
  // failures are listed in `unmatched_` when refinement or growth will try them again.
  inline __attribute__((always_inline)) bool Accept(const Candidate& c, const NccMatch& match, double threshold) {
    bool ok = match.found && match.score >= threshold;
    if (ok && want_runner_up_) ok = match.score - match.runner_up >= options_.uniqueness_margin();
    float u_right = match.u_sub, v_right = match.v_sub;
    if (ok && any_further_check_) ok = FurtherChecks(c, match, &u_right, &v_right);
    if (!ok) {
      if (refine_unmatched_ || grow_) unmatched_.push_back(c);
      return false;
    }
    TerrainPoint& p = map_.points.emplace_back();
    p.u = static_cast<float>(c.u);
    p.v = static_cast<float>(c.v);
    p.u_right = u_right;
    p.v_right = v_right;
    p.score = match.score;
    p.step_px = static_cast<std::uint8_t>(step_);
    return true;
  }
  // The search of one candidate through Match(): the epipolar band over the geometry's column
  // range for the whole disparity range or, when `near` is set, only column offsets u1 - u2 in
  // [d_lo, d_hi].
  NccMatch Search(const Candidate& c, bool near, double d_lo, double d_hi) const {
    SearchBand band;
    geometry_.RightSearchFor(c.u, c.v, options_.min_disparity_px(), options_.max_disparity_px(), &band.line,
                             &band.u_min, &band.u_max);
    if (near) {
      band.u_min = std::max(band.u_min, c.u - d_hi);
      band.u_max = std::min(band.u_max, c.u - d_lo);
    }
    band.band_rows = static_cast<int>(options_.epipolar_band_rows());
    band.slack_cols = static_cast<int>(options_.epipolar_slack_cols());
    band.max_row_offset = static_cast<int>(options_.max_row_offset_px());
    return matcher_->Match(NccMatcher::kLeft, c.u, c.v, band, options_.subpixel(), want_runner_up_);
  }
  void Triangulate(TerrainPoint* p) const { terrain_mapper_internal::TriangulatePoint(geometry_, metric_, p); }

  TerrainMapper& m_;
  const proto::TerrainMapOptions& options_;
  const cv::Mat& left_;
  const cv::Mat& right_;
  const StereoGeometry& geometry_;
  const DangerRule& danger_;
  TerrainMap& map_;
  // The ground each row is compared with: the thesis's one signature for every row, or the row
  // median when asked for.
  std::vector<std::array<float, kHaarChannels>> ground_by_row_;
  NccMatcher* matcher_ = nullptr;
  PixelBox area_;
  int cache_width_ = 0;
  // Per pixel scheduling state, through raw pointers: a byte store may alias anything, so through
  // the mapper's vectors every scheduled pixel reloaded both vectors' data pointers.
  terrain_mapper_internal::LevelScheduler scheduler_{};
  int level_index_ = 1;  // the level being scheduled: candidates of level k carry level_of_ == k
  int step_ = 0;
  int last_step_ = 0;  // the step of the last level correlated, whose failures `unmatched_` holds
  std::vector<Candidate>& interesting_;
  std::vector<Candidate>& unmatched_;
  int examined_ = 0;
  bool test_interest_ = true;  // false at levels the option inherit_interest_below_step_px covers
  terrain_mapper_internal::Clock::time_point interest_start_;
  // What the options ask for, read once.
  const bool metric_;  // a geometry without metric scale triangulates nothing
  const bool rows_only_;
  const bool want_runner_up_;
  const bool refine_unmatched_;
  const bool grow_;
  const bool refine_epipolar_;
  const bool any_further_check_;
  const double threshold_;
};

}  // namespace rover
