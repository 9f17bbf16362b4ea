#include "rover_server/perception/ncc_matcher.h"

#include <algorithm>
#include <cmath>

#include "rover_server/perception/ncc_kernels.h"

// MatchRowRun(): the rectified pair's dense rows, matched as runs that share one table of column
// products.

namespace rover {

using ncc_internal::ColumnProductPrefix;
using ncc_internal::ColumnProductPrefix8Avx2;
using ncc_internal::InterleaveRowPairs;
using ncc_internal::MatchRunEightAvx2;
using ncc_internal::ParabolaOffset;
using ncc_internal::TableDepth;

void NccMatcher::MatchRowRun(int v, const int* us, int count, int d_lo, int d_hi, const int* d_lo_each,
                             const int* d_hi_each, bool subpixel, bool runner_up, NccMatch* out) const {
  if (count <= 0 || v < half_ || v >= height_ - half_ || d_lo > d_hi) {
    for (int i = 0; i < count; ++i) out[i] = NccMatch();
    return;
  }
  const ImageStats& L = stats_[kLeft];
  const ImageStats& R = stats_[kRight];
  // Columns x in [x0, x0 + span) cover every window of the run.
  const int x0 = us[0] - half_;
  const int span = us[count - 1] + half_ - x0 + 1;
  const int depth = d_hi - d_lo + 1;
  // The same searches one window at a time, for the corners the shared table cannot serve.
  auto per_pixel = [&] {
    for (int i = 0; i < count; ++i) {
      SearchBand band;
      band.line = {0.0, 1.0, -static_cast<double>(v)};
      band.u_min = us[i] - (d_hi_each ? d_hi_each[i] : d_hi);
      band.u_max = us[i] - (d_lo_each ? d_lo_each[i] : d_lo);
      band.max_row_offset = 0;
      out[i] = Match(kLeft, us[i], v, band, subpixel, runner_up);
    }
  };
  if (x0 < 0 || us[count - 1] + half_ >= width_ || depth > 1024) {
    // Runs touching the image edge, or absurd ranges, go through the per-pixel path.
    per_pixel();
    return;
  }
  // The table holds right offsets j = 0 .. table_depth - 1 from x - d_hi, i.e. disparities
  // d_hi - j (rounded-up depths reach below d_lo; those entries are never read). Right columns
  // left of the image read the padding at the end of the previous row; windows that would use
  // them are excluded below, so those products never reach a score.
  const int table_depth = TableDepth(depth);
  // Scratch only grows (a run reads just its own part): a resize that shrank or grew by turns
  // took a data-dependent branch every run (cachegrind's branch model counted it mispredicted).
  const std::size_t table_size = static_cast<std::size_t>(span + 1) * table_depth;
  if (column_products_.size() < table_size) column_products_.resize(table_size);
  const std::size_t stride_l = L.image.step, stride_r = R.image.step;
  const unsigned char* left_top = L.image.data + static_cast<std::size_t>(v - half_) * stride_l + x0;
  const std::ptrdiff_t right_offset =
      static_cast<std::ptrdiff_t>(v - half_) * static_cast<std::ptrdiff_t>(stride_r) + x0 - d_hi;
  if (right_offset < 0 || x0 + span - d_hi + table_depth > static_cast<int>(stride_r) * (height_ + 1)) {
    // Reading before the first row of the buffer: the per-pixel path handles this corner.
    per_pixel();
    return;
  }
  static const bool have_avx2 = __builtin_cpu_supports("avx2");
  if (have_avx2 && table_depth == 8) {
    if (!row_pairs_ready_) {
      // Once a frame, on the first run: both images' rows interleaved in pairs.
      InterleaveRowPairs(L.image, &row_pairs_[kLeft]);
      InterleaveRowPairs(R.image, &row_pairs_[kRight]);
      row_pairs_ready_ = true;
    }
    const std::size_t left_at = static_cast<std::size_t>(v - half_) * stride_l + x0;
    ColumnProductPrefix8Avx2(row_pairs_[kLeft].data() + left_at, row_pairs_[kRight].data() + right_offset, stride_l,
                             window_, span, column_products_.data());
  } else {
    ColumnProductPrefix(left_top, stride_l, R.image.data + right_offset, stride_r, window_, span, table_depth,
                        column_products_.data());
  }

  const std::int32_t n = window_ * window_;
  const std::int32_t* sum_l = L.sum.data() + static_cast<std::size_t>(v) * width_;
  const std::int32_t* sum_r = R.sum.data() + static_cast<std::size_t>(v) * width_;
  const float* inv_l = L.inv_sqrt_var.data() + static_cast<std::size_t>(v) * width_;
  const float* inv_r = R.inv_sqrt_var.data() + static_cast<std::size_t>(v) * width_;
  if (run_scores_.size() < static_cast<std::size_t>(depth)) run_scores_.resize(static_cast<std::size_t>(depth));
  float* scores = run_scores_.data();
  // Eq. 3.5 along the row for pixel u whose best is scores[best] (disparity d_lo + best), own
  // range [lo, hi]. Right column u2 - 1 is disparity d + 1 and u2 + 1 is d - 1. Outside this
  // pixel's range they were not scored; the run's table usually still holds their cross terms
  // (near-parent ranges often peak at their edge), else they are scored directly. Either way the
  // same value Score() gives, -1 for a window off the image or without variance.
  const float* inv_l_row = inv_l;
  auto Subpixel = [&](int u, int best, int lo, int hi, NccMatch* m) {
    const float il = inv_l_row[u];
    const std::int32_t* upper = column_products_.data() + static_cast<std::size_t>(u + half_ + 1 - x0) * table_depth;
    const std::int32_t* lower = column_products_.data() + static_cast<std::size_t>(u - half_ - x0) * table_depth;
    const std::int32_t sl = sum_l[u];
    auto neighbour = [&](int d) {
      const int u2 = u - d;
      if (u2 < half_ || u2 > width_ - 1 - half_) return -1.0f;
      const int j = d_hi - d;
      if (j < 0 || j >= table_depth) return ScoreWithPatchAt(u, v, u2);
      if (inv_r[u2] == 0.0f) return -1.0f;
      const std::int32_t covariance = n * (upper[j] - lower[j]) - sl * sum_r[u2];
      return static_cast<float>(covariance) * il * inv_r[u2];
    };
    const int d_best = d_lo + best;
    const float minus = best + 1 <= hi - d_lo ? scores[best + 1] : neighbour(d_best + 1);
    const float plus = best - 1 >= lo - d_lo ? scores[best - 1] : neighbour(d_best - 1);
    if (minus > -1.0f && plus > -1.0f) {
      m->u_sub += ParabolaOffset(minus, m->score, plus);
      m->sharpness = 2.0f * m->score - minus - plus;
    }
  };
  // The scalar path, for any depth.
  auto match_point = [&](int i) {
    out[i] = NccMatch();
    const int u = us[i];
    const float il = inv_l[u];
    if (il == 0.0f) return;
    // This pixel's own range, clipped so its right window stays inside the image.
    const int lo = std::max(d_lo_each ? d_lo_each[i] : d_lo, std::max(d_lo, u - (width_ - 1 - half_)));
    const int hi = std::min(d_hi_each ? d_hi_each[i] : d_hi, std::min(d_hi, u - half_));
    if (lo > hi) return;
    const std::int32_t* upper = column_products_.data() + static_cast<std::size_t>(u + half_ + 1 - x0) * table_depth;
    const std::int32_t* lower = column_products_.data() + static_cast<std::size_t>(u - half_ - x0) * table_depth;
    const std::int32_t sl = sum_l[u];
    int best = -1;
    float best_score = -1.5f;
    for (int d = lo; d <= hi; ++d) {
      const int di = d - d_lo;
      const int j = d_hi - d;
      const int u2 = u - d;
      // n * sum(LR) - sum(L) sum(R) = n^2 * covariance, exact in int32 for windows up to 11:
      // the same quantity Match() computes. A flat right window has inverse 0 and scores 0.
      const std::int32_t covariance = n * (upper[j] - lower[j]) - sl * sum_r[u2];
      scores[di] = static_cast<float>(covariance) * il * inv_r[u2];
      if (scores[di] > best_score) {
        best_score = scores[di];
        best = di;
      }
    }
    if (best < 0) return;
    NccMatch& m = out[i];
    m.found = true;
    m.u = u - (d_lo + best);
    m.v = v;
    m.score = best_score;
    m.candidates = hi - lo + 1;
    m.u_sub = static_cast<float>(m.u);
    m.v_sub = static_cast<float>(v);
    if (runner_up) {
      float second = -2.0f;
      for (int di = lo - d_lo; di <= hi - d_lo; ++di) {
        if (std::abs(di - best) > 1) second = std::max(second, scores[di]);
      }
      m.runner_up = second;
    }
    if (subpixel) Subpixel(u, best, lo, hi, &m);
  };
  if (have_avx2 && table_depth == 8) {
    if (run_leftover_.size() < static_cast<std::size_t>(count)) run_leftover_.resize(static_cast<std::size_t>(count));
    const int left_over = MatchRunEightAvx2(v, us, count, d_lo, d_hi, d_lo_each, d_hi_each, subpixel, runner_up, half_,
                                            width_, x0, column_products_.data(), sum_l, inv_l, sum_r, inv_r, out,
                                            run_leftover_.data());
    for (int k = 0; k < left_over; ++k) match_point(run_leftover_[k]);
  } else {
    for (int i = 0; i < count; ++i) match_point(i);
  }
}

float NccMatcher::ScoreWithPatchAt(int u1, int v1, int u2) const { return Score(kLeft, u1, v1, u2, v1); }

}  // namespace rover
