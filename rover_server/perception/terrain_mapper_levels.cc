#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "rover_server/perception/epipolar_refinement.h"
#include "rover_server/perception/integer_rounding.h"
#include "rover_server/perception/ncc_matcher.h"
#include "rover_server/perception/terrain_mapper_frame.h"

// The levels of the refinement (thesis 3.1.3-3.1.6): interest points on the coarse grid,
// correlation (one search per candidate, or row runs on the dense levels of a rectified pair),
// triangulation, and the next level scheduled around the dangerous points.

namespace rover {

using terrain_mapper_internal::AppendCandidate;
using terrain_mapper_internal::Clock;
using terrain_mapper_internal::ForEachMarked;
using terrain_mapper_internal::LevelScheduler;
using terrain_mapper_internal::Ms;
using terrain_mapper_internal::TriangulatePoint;

namespace {

// Appends every pixel of the box marked `mark` as a candidate {u, v, parent disparity}, in raster
// order, and its packed u | v << 16 to `uv`: the inheriting levels' tens of thousands. A function
// of its own, not inlined, so that its loop keeps its pointers and counters in registers (inlined,
// they were spilled to the stack and reloaded for every candidate).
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

// The pass after a level's correlation over its new points: each triangulated (with metric
// scale), counted when dangerous and, below the last level, its neighbourhood scheduled for the
// next. Returns how many were dangerous. A function of its own, not inlined: inlined into the
// level loop, its loop's values were spilled to the stack.
__attribute__((noinline)) int TriangulateAndSchedule(TerrainPoint* begin, TerrainPoint* end,
                                                     const StereoGeometry& geometry, bool metric,
                                                     const DangerRule& danger, bool last, int reach, int half,
                                                     const LevelScheduler& scheduler) {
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

void TerrainMapper::Frame::SeedFirstLevel() {
  // Per pixel: the level (1-based) that examined it, 0 if none yet, and the disparity of the
  // point whose refinement scheduled it. Candidates of a level are read back in raster order,
  // which keeps memory access local and lets dense rows be matched as runs.
  const std::size_t pixels = static_cast<std::size_t>(left_.cols) * left_.rows;
  m_.level_of_.assign(pixels, 0);
  // Read only where level_of_ marks a pixel scheduled, which writes it too: no clearing needed.
  m_.parent_disparity_.resize(pixels);
  level_index_ = 1;
  scheduler_ = LevelScheduler{m_.level_of_.data(), m_.parent_disparity_.data(), left_.cols, area_,
                              static_cast<unsigned char>(level_index_)};

  cache_width_ = (left_.cols + 1) / 2;
  const std::size_t cache_cells = static_cast<std::size_t>(cache_width_) * ((left_.rows + 1) / 2);
  if (m_.signature_stamp_.size() != cache_cells || ++m_.frame_ == 0) {
    m_.signature_cache_.assign(cache_cells, {});
    m_.signature_stamp_.assign(cache_cells, 0);
    m_.frame_ = 1;
  }
  step_ = static_cast<int>(options_.initial_step_px());
  examined_ = 0;
  test_interest_ = true;
  interesting_.clear();
  interest_start_ = Clock::now();
  for (int v = area_.y0 + step_ / 2; v < area_.y1; v += step_) {
    for (int u = area_.x0 + step_ / 2; u < area_.x1; u += step_) {
      m_.level_of_[static_cast<std::size_t>(v) * left_.cols + u] = 1;
      Consider(u, v, std::nanf(""));
    }
  }
  map_.points.reserve(static_cast<std::size_t>(examined_) * 4);
}

void TerrainMapper::Frame::RunLevels() {
  SeedFirstLevel();
  // Each level runs in passes (interest, correlation, triangulation and refinement) so the stage
  // times cost a few clock reads per level, not per point.
  last_step_ = step_;
  for (;;) {
    last_step_ = step_;
    TerrainLevelStats stats;
    stats.step_px = step_;
    stats.examined = examined_;
    stats.interesting = static_cast<int>(interesting_.size());
    const bool last = step_ <= static_cast<int>(options_.final_step_px());
    const auto tc = Clock::now();

    const std::size_t level_begin = map_.points.size();
    unmatched_.clear();
    CorrelateLevel();
    stats.matched = static_cast<int>(map_.points.size() - level_begin);
    const auto tt = Clock::now();

    ++level_index_;
    scheduler_.mark = static_cast<unsigned char>(level_index_);
    const int half = step_ / 2;
    // 3.1.6: search around the point at half the step, over (step)^2 (the prose) or out to
    // +- step (the pseudo-code).
    const int reach = options_.refine_full_step_reach() ? step_ : half;
    stats.dangerous = TriangulateAndSchedule(map_.points.data() + level_begin, map_.points.data() + map_.points.size(),
                                             geometry_, metric_, danger_, last, reach, half, scheduler_);
    // Interesting points without a match have no depth to call them safe: with the option they
    // are refined as if dangerous, their children searching the whole range.
    const bool refine_blind = refine_unmatched_ && !last && !unmatched_.empty();
    if (refine_blind) {
      for (const Candidate& c : unmatched_) scheduler_.Around(c.u, c.v, reach, half, std::nanf(""));
    }
    const auto te = Clock::now();
    map_.times.interest_ms += Ms(interest_start_, tc);
    map_.times.correlation_ms += Ms(tc, tt);
    map_.times.triangulation_ms += Ms(tt, te);
    map_.levels.push_back(stats);
    if (last || (stats.dangerous == 0 && !refine_blind)) break;
    ReadNextLevel();
    if (examined_ == 0) break;
  }
}

void TerrainMapper::Frame::ReadNextLevel() {
  interest_start_ = Clock::now();
  step_ /= 2;
  test_interest_ = step_ >= static_cast<int>(options_.inherit_interest_below_step_px());
  examined_ = 0;
  interesting_.clear();
  const unsigned char mark = static_cast<unsigned char>(level_index_);
  if (test_interest_) {
    for (int v = area_.y0; v < area_.y1; ++v) {
      const std::size_t row_start = static_cast<std::size_t>(v) * left_.cols;
      const float* parents = m_.parent_disparity_.data() + row_start;
      ForEachMarked(m_.level_of_.data() + row_start, area_.x0, area_.x1, mark,
                    [&](int u) { Consider(u, v, parents[u]); });
    }
  } else {
    // Levels that inherit interest take every candidate (AddCandidate's work, without
    // Consider()'s call).
    AppendMarked(m_.level_of_.data(), m_.parent_disparity_.data(), left_.cols, area_, mark, &interesting_,
                 &map_.interesting_uv);
    examined_ = static_cast<int>(interesting_.size());
  }
}

void TerrainMapper::Frame::CorrelateLevel() {
  // Near-parent searches of a rectified pair go through the run path at every refined level:
  // for a handful of disparities its fixed cost is a fraction of Match()'s (the same scores and
  // runner-up on a single row; only exact ties may resolve to the other disparity).
  const bool near_parent = options_.refine_disparity_radius_px() > 0.0 && level_index_ > 1;
  if (rows_only_ && (step_ <= 2 || near_parent)) {
    CorrelateRowRuns();
    return;
  }
  for (const Candidate& c : interesting_) {
    // Near the parent's match when refine_disparity_radius_px asks: its column offset, +- the
    // radius; otherwise the whole range.
    double d_lo, d_hi;
    DisparityRange(c, &d_lo, &d_hi);
    const bool near = options_.refine_disparity_radius_px() > 0.0 && !std::isnan(c.parent_disparity);
    Accept(c, Search(c, near, d_lo, d_hi), threshold_);
  }
}

void TerrainMapper::Frame::CorrelateRowRuns() {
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
  if (m_.run_u_.size() < static_cast<std::size_t>(kMaxRunColumns)) {
    m_.run_u_.resize(kMaxRunColumns);
    m_.run_lo_.resize(kMaxRunColumns);
    m_.run_hi_.resize(kMaxRunColumns);
  }
  if (m_.run_matches_.size() < static_cast<std::size_t>(kMaxRunColumns)) m_.run_matches_.resize(kMaxRunColumns);
  const bool subpixel = options_.subpixel();
  const Candidate* const candidates = interesting_.data();
  const std::size_t count = interesting_.size();
  int n = 0;  // the run so far: candidates[k - n, k)
  int run_d_lo = 0, run_d_hi = 0;
  auto match_run = [&](std::size_t end) {
    const Candidate* run = candidates + (end - n);
    matcher_->MatchRowRun(run[0].v, m_.run_u_.data(), n, run_d_lo, run_d_hi, m_.run_lo_.data(), m_.run_hi_.data(),
                          subpixel, want_runner_up_, m_.run_matches_.data());
    for (int q = 0; q < n; ++q) Accept(run[q], m_.run_matches_[q], threshold_);
  };
  for (std::size_t k = 0; k < count; ++k) {
    const Candidate& c = candidates[k];
    double lo_d, hi_d;
    DisparityRange(c, &lo_d, &hi_d);
    const int lo = CeilToInt(lo_d), hi = FloorToInt(hi_d);
    if (n > 0) {
      const Candidate& previous = candidates[k - 1];
      const bool joins = c.v == previous.v && c.u - previous.u <= kMaxGap && c.u - m_.run_u_[0] < kMaxRunColumns &&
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
    m_.run_u_[n] = c.u;
    m_.run_lo_[n] = lo;
    m_.run_hi_[n] = hi;
    ++n;
  }
  if (n > 0) match_run(count);
}

bool TerrainMapper::Frame::FurtherChecks(const Candidate& c, const NccMatch& match, float* u_right,
                                         float* v_right) const {
  bool ok = true;
  if (options_.left_right_check()) {
    // The reverse search covers the whole disparity range: an occluded point's best match
    // matches back to some other pixel, which is what the check is for.
    SearchBand back;
    back.line = geometry_.LeftLineFor(match.u, match.v);
    back.u_min = match.u + options_.min_disparity_px();
    back.u_max = match.u + options_.max_disparity_px();
    back.band_rows = static_cast<int>(options_.epipolar_band_rows());
    back.slack_cols = static_cast<int>(options_.epipolar_slack_cols());
    back.max_row_offset = static_cast<int>(options_.max_row_offset_px());
    const NccMatch reverse = matcher_->Match(NccMatcher::kRight, match.u, match.v, back, false);
    ok = reverse.found && std::abs(reverse.u - c.u) <= options_.left_right_tolerance_px() &&
         std::abs(reverse.v - c.v) <= options_.left_right_tolerance_px();
  }
  if (ok && options_.min_peak_sharpness() > 0.0) ok = match.sharpness >= options_.min_peak_sharpness();
  if (ok && options_.half_window_min_score() > 0.0) {
    const int h = matcher_->half();
    const float need = static_cast<float>(options_.half_window_min_score());
    // A flat half (score -2) says nothing about the match and does not veto it; a half with
    // texture that does not match at this offset does.
    auto half_agrees = [&](int x0, int y0, int x1, int y1) {
      const float score = matcher_->SubWindowScore(NccMatcher::kLeft, c.u, c.v, match.u, match.v, x0, y0, x1, y1);
      return score == -2.0f || score >= need;
    };
    ok = half_agrees(-h, -h, 0, h) && half_agrees(0, -h, h, h) && half_agrees(-h, -h, h, 0) && half_agrees(-h, 0, h, h);
  }
  if (ok && refine_epipolar_) {
    ok = RefineMatchForOptions(options_, left_, right_, c.u, c.v, geometry_, u_right, v_right);
  }
  return ok;
}

}  // namespace rover
