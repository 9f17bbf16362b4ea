#include <algorithm>
#include <vector>

#include "rover_server/perception/shifted_window.h"
#include "rover_server/perception/terrain_mapper_frame.h"

// Growth (TerrainMapOptions.grow_disparity_radius_px): after the last level, its unmatched
// candidates are searched again near the median disparity of their matched neighbours, round
// after round, so that matches spread from the points the levels found.

namespace rover {

using terrain_mapper_internal::Clock;
using terrain_mapper_internal::MovePoint;
using terrain_mapper_internal::Ms;

namespace {

// At most this many rounds of growth (grow_disparity_radius_px), each of which lets matches
// spread one step further from the points the levels found: 32 steps of 4 px cross the widest
// rock a 256 px image holds.
constexpr int kMaxGrowRounds = 32;

}  // namespace

bool TerrainMapper::Frame::AcceptShifted(const Candidate& c, int shift, double d_lo, double d_hi, double threshold) {
  const int h = matcher_->half();
  NccMatch best;
  Candidate best_c = c;
  for (const auto& o : ShiftedWindowOffsets(shift)) {
    Candidate s = c;
    s.u += o[0];
    s.v += o[1];
    if (s.u < h || s.v < h || s.u >= left_.cols - h || s.v >= left_.rows - h) continue;
    const NccMatch m = Search(s, true, d_lo, d_hi);
    if (m.found && (!best.found || m.score > best.score)) {
      best = m;
      best_c = s;
    }
  }
  if (!best.found || !PixelSidesWithShift(left_, c.u, c.v, best_c.u - c.u, best_c.v - c.v, h) ||
      !Accept(best_c, best, threshold)) {
    return false;
  }
  MovePoint(static_cast<float>(c.u - best_c.u), static_cast<float>(c.v - best_c.v), &map_.points.back());
  return true;
}

void TerrainMapper::Frame::Grow() {
  if (!grow_ || unmatched_.empty()) return;
  const int step = last_step_;
  const auto tg = Clock::now();
  const std::size_t grow_begin = map_.points.size();
  const double radius = options_.grow_disparity_radius_px();
  const double grow_threshold = options_.grow_correlation_threshold();
  // Every point so far sits on the last level's lattice (refinement moves by multiples of the
  // step), so a candidate's matched neighbours are at +- step.
  std::vector<int>& point_index = m_.point_index_;
  point_index.assign(static_cast<std::size_t>(left_.cols) * left_.rows, -1);
  for (std::size_t k = 0; k < map_.points.size(); ++k) {
    const TerrainPoint& p = map_.points[k];
    point_index[static_cast<std::size_t>(p.v) * left_.cols + static_cast<std::size_t>(p.u)] = static_cast<int>(k);
  }
  // A failed candidate is tried again only once it has more matched neighbours than when it
  // last failed, so each round costs a search per candidate on the frontier, not per failure.
  std::vector<Candidate>& pending = m_.grow_pending_;
  std::vector<int>& tried_with = m_.grow_tried_with_;
  pending.assign(unmatched_.begin(), unmatched_.end());
  tried_with.assign(pending.size(), 0);
  float around[8];
  // grow_shifted_window_px: the best of the eight off-centre windows, its disparity given to
  // the candidate's pixel when the pixel sides with it (shifted_window.h).
  const int shift = static_cast<int>(options_.grow_shifted_window_px());
  for (int round = 0; round < kMaxGrowRounds && !pending.empty(); ++round) {
    const std::size_t before = map_.points.size();
    std::size_t kept = 0;
    for (std::size_t i = 0; i < pending.size(); ++i) {
      const Candidate& c = pending[i];
      int n = 0;
      for (int dy = -step; dy <= step; dy += step) {
        for (int dx = -step; dx <= step; dx += step) {
          const int x = c.u + dx, y = c.v + dy;
          if ((dx == 0 && dy == 0) || x < 0 || y < 0 || x >= left_.cols || y >= left_.rows) continue;
          const int k = point_index[static_cast<std::size_t>(y) * left_.cols + x];
          if (k >= 0) around[n++] = map_.points[static_cast<std::size_t>(k)].disparity();
        }
      }
      bool matched = false;
      if (n > tried_with[i]) {
        tried_with[i] = n;
        std::nth_element(around, around + n / 2, around + n);
        const double d = around[n / 2];
        matched = Accept(c, Search(c, true, d - radius, d + radius), grow_threshold);
        if (!matched && shift > 0 && n >= static_cast<int>(options_.grow_shifted_min_neighbours())) {
          matched = AcceptShifted(c, shift, d - radius, d + radius, grow_threshold);
        }
      }
      if (matched) {
        TerrainPoint& p = map_.points.back();
        p.step_px = static_cast<std::uint8_t>(step);
        Triangulate(&p);
        point_index[static_cast<std::size_t>(c.v) * left_.cols + c.u] = static_cast<int>(map_.points.size() - 1);
      } else {
        pending[kept] = c;
        tried_with[kept] = tried_with[i];
        ++kept;
      }
    }
    pending.resize(kept);
    tried_with.resize(kept);
    if (map_.points.size() == before) break;
  }
  unmatched_.clear();  // Accept() listed every failed attempt there
  map_.levels.back().grown = static_cast<int>(map_.points.size() - grow_begin);
  map_.times.correlation_ms += Ms(tg, Clock::now());
}

}  // namespace rover
