#include "rover_server/perception/ncc_matcher.h"

#include <algorithm>
#include <cmath>

#include <immintrin.h>

#include <opencv2/core.hpp>

#include "rover_server/perception/integer_rounding.h"
#include "rover_server/perception/ncc_kernels.h"

// The matcher's window statistics, its scores, and Match(): the search of an epipolar band. The
// row runs are in ncc_row_run.cc, the SIMD kernels in ncc_kernels.cc and ncc_row_run_kernels.cc.

namespace rover {

using ncc_internal::ComputeWindowStats;
using ncc_internal::DotCandidates;
using ncc_internal::DotCandidatesPairsAvx2;
using ncc_internal::InterleaveColumnPairs;
using ncc_internal::kMaxSpan;
using ncc_internal::kMaxWindow;
using ncc_internal::kPatchStride;
using ncc_internal::PairWeights;
using ncc_internal::ParabolaOffset;
using ncc_internal::ScoreRowAvx2;

void NccMatcher::MakeStats(const cv::Mat& image, int window, ImageStats* out) {
  ImageStats& s = *out;
  // A copy with kPatchStride spare columns (and a spare row) so the vector loads past a window's
  // last column stay inside the buffer. create() keeps the buffer when the size is unchanged.
  s.image.create(image.rows + 1, image.cols + kPatchStride, CV_8UC1);
  s.image.setTo(cv::Scalar(0));
  image.copyTo(s.image(cv::Rect(0, 0, image.cols, image.rows)));
  const int w = image.cols, h = image.rows, half = window / 2;
  const std::size_t pixels = static_cast<std::size_t>(w) * h;
  // Zeros where the window leaves the image (the border rows, and the border columns of the
  // others); WindowStats writes everything else, so the buffers need no clearing beyond that.
  s.sum.resize(pixels);
  s.inv_sqrt_var.resize(pixels);
  auto clear = [&](std::size_t from, std::size_t count) {
    std::fill_n(s.sum.data() + from, count, 0);
    std::fill_n(s.inv_sqrt_var.data() + from, count, 0.0f);
  };
  clear(0, static_cast<std::size_t>(half) * w);
  clear(static_cast<std::size_t>(h - half) * w, static_cast<std::size_t>(half) * w);
  for (int y = half; y < h - half; ++y) {
    clear(static_cast<std::size_t>(y) * w, half);
    clear(static_cast<std::size_t>(y) * w + w - half, half);
  }
  std::vector<std::int32_t> col_sum(w), col_sq(w), row_sum(w), row_sq(w);
  std::vector<float> var(w);
  ComputeWindowStats(image.data, image.step, w, h, window, col_sum.data(), col_sq.data(), row_sum.data(),
                     row_sq.data(), var.data(), s.sum.data(), s.inv_sqrt_var.data());
}

NccMatcher::NccMatcher(const cv::Mat& left, const cv::Mat& right, int window) : window_(window), half_(window / 2) {
  CV_Assert(window >= 3 && window % 2 == 1 && window <= kMaxWindow);
  for (int i = 0; i < 16; ++i) lane_mask_[i] = i < window ? -1 : 0;
  Reset(left, right);
}

void NccMatcher::Reset(const cv::Mat& left, const cv::Mat& right) {
  CV_Assert(left.type() == CV_8UC1 && right.type() == CV_8UC1 && left.size() == right.size());
  width_ = left.cols;
  height_ = left.rows;
  MakeStats(left, window_, &stats_[kLeft]);
  MakeStats(right, window_, &stats_[kRight]);
  row_pairs_ready_ = false;
  column_pairs_ready_ = false;
}

void NccMatcher::Patch(const ImageStats& s, int u, int v, std::int16_t* patch) const {
  const std::int32_t sum = s.sum[static_cast<std::size_t>(v) * width_ + u];
  const __m128i n = _mm_set1_epi16(static_cast<short>(window_ * window_));
  const __m128i mean_term = _mm_set1_epi16(static_cast<short>(sum));
  const __m128i zero = _mm_setzero_si128();
  const __m128i mask0 = _mm_load_si128(reinterpret_cast<const __m128i*>(lane_mask_));
  const std::size_t stride = s.image.step;
  const unsigned char* row = s.image.data + static_cast<std::size_t>(v - half_) * stride + (u - half_);
  // w^2 * I - sum fits int16 for windows up to 11 (121 * 255 < 32768). Lanes past the window are
  // zeroed so they add nothing to the dot products; the second chunk exists only past 8 columns.
  for (int dy = 0; dy < window_; ++dy, row += stride) {
    std::int16_t* out = patch + dy * kPatchStride;
    const __m128i p0 = _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(row)), zero);
    _mm_store_si128(reinterpret_cast<__m128i*>(out), _mm_and_si128(_mm_sub_epi16(_mm_mullo_epi16(p0, n), mean_term), mask0));
    if (window_ > 8) {
      const __m128i mask1 = _mm_load_si128(reinterpret_cast<const __m128i*>(lane_mask_ + 8));
      const __m128i p1 = _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(row + 8)), zero);
      _mm_store_si128(reinterpret_cast<__m128i*>(out + 8), _mm_and_si128(_mm_sub_epi16(_mm_mullo_epi16(p1, n), mean_term), mask1));
    }
  }
}

float NccMatcher::ScoreWithPatch(const std::int16_t* patch, float inv_a, Side other, int u2, int v2) const {
  if (!Inside(u2, v2)) return -1.0f;
  const ImageStats& b = stats_[other];
  const float inv_b = b.inv_sqrt_var[static_cast<std::size_t>(v2) * width_ + u2];
  if (inv_b == 0.0f) return -1.0f;
  std::int32_t dot = 0;
  DotCandidates(patch, window_, b.image.ptr<unsigned char>(v2 - half_) + (u2 - half_), b.image.step, 1, &dot);
  return static_cast<float>(dot) * inv_a * inv_b;
}

float NccMatcher::Score(Side from, int u1, int v1, int u2, int v2) const {
  if (!Inside(u1, v1) || !Inside(u2, v2)) return -1.0f;
  const ImageStats& a = stats_[from];
  const ImageStats& b = stats_[1 - from];
  (void)b;
  const float inv_a = a.inv_sqrt_var[static_cast<std::size_t>(v1) * width_ + u1];
  if (inv_a == 0.0f) return -1.0f;
  alignas(16) std::int16_t patch[kMaxWindow * kPatchStride];
  Patch(a, u1, v1, patch);
  return ScoreWithPatch(patch, inv_a, static_cast<Side>(1 - from), u2, v2);
}

float NccMatcher::SubWindowScore(Side from, int u1, int v1, int u2, int v2, int x0, int y0, int x1, int y1) const {
  if (!Inside(u1, v1) || !Inside(u2, v2)) return -1.0f;
  const cv::Mat& a = stats_[from].image;
  const cv::Mat& b = stats_[1 - from].image;
  std::int64_t sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  for (int dy = y0; dy <= y1; ++dy) {
    const unsigned char* ra = a.ptr<unsigned char>(v1 + dy) + u1;
    const unsigned char* rb = b.ptr<unsigned char>(v2 + dy) + u2;
    for (int dx = x0; dx <= x1; ++dx) {
      const std::int64_t pa = ra[dx], pb = rb[dx];
      sa += pa;
      sb += pb;
      saa += pa * pa;
      sbb += pb * pb;
      sab += pa * pb;
    }
  }
  const std::int64_t n = static_cast<std::int64_t>(x1 - x0 + 1) * (y1 - y0 + 1);
  const double var_a = static_cast<double>(n * saa - sa * sa), var_b = static_cast<double>(n * sbb - sb * sb);
  // The same floor as the full windows': about one grey level of standard deviation.
  const double floor_var = static_cast<double>(n) * static_cast<double>(n);
  if (!(var_a > floor_var) || !(var_b > floor_var)) return -2.0f;
  return static_cast<float>(static_cast<double>(n * sab - sa * sb) / std::sqrt(var_a * var_b));
}

NccMatch NccMatcher::Match(Side from, int u, int v, const SearchBand& band, bool subpixel, bool runner_up) const {
  NccMatch best;
  if (!Inside(u, v)) return best;
  const ImageStats& a = stats_[from];
  const ImageStats& b = stats_[1 - from];
  const float inv_a = a.inv_sqrt_var[static_cast<std::size_t>(v) * width_ + u];
  if (inv_a == 0.0f || !(std::abs(band.line.b) > 1e-9)) return best;
  alignas(16) std::int16_t patch[kMaxWindow * kPatchStride];
  Patch(a, u, v, patch);
  const Side other = static_cast<Side>(1 - from);

  const int col_lo = std::max(half_, static_cast<int>(std::ceil(band.u_min)) - band.slack_cols);
  const int col_hi = std::min(width_ - 1 - half_, static_cast<int>(std::floor(band.u_max)) + band.slack_cols);
  if (col_lo > col_hi) return best;
  // Rows the band touches: around the line at both ends of the column range.
  const double r0 = band.line.RowAt(col_lo), r1 = band.line.RowAt(col_hi);
  const int row_lo = std::max(std::max(half_, v - band.max_row_offset),
                              static_cast<int>(std::floor(std::min(r0, r1))) - band.band_rows);
  const int row_hi = std::min(std::min(height_ - 1 - half_, v + band.max_row_offset),
                              static_cast<int>(std::ceil(std::max(r0, r1))) + band.band_rows);
  const bool level_line = band.line.a == 0.0;  // rectified pairs: every column lies on one row

  std::int32_t acc[kMaxSpan + 8];  // DotCandidatesPairsAvx2 fills whole groups of eight
  float scores[kMaxSpan];
  float best_row_scores[kMaxSpan];
  int best_row_start = 0, best_row_count = 0;
  float best_score = -2.0f;
  int best_u = 0, best_v = 0;
  // The runner-up: the best score seen more than one pixel from the best. Tracked on the fly, so
  // a score beside an earlier best that a later best displaced is not counted: the margin test it
  // serves errs towards keeping a match, never towards inventing ambiguity.
  float second = -2.0f;
  // Calibrated pairs' bands are searched eight candidates at a time from the images' column
  // pairs, built on a frame's first such search. Rectified pairs search only their coarse level
  // through here (a few hundred points a frame), which would not repay building the pairs.
  static const bool have_avx2 = __builtin_cpu_supports("avx2");
  const bool by_pairs = have_avx2 && !level_line;
  if (by_pairs && !column_pairs_ready_) {
    InterleaveColumnPairs(stats_[kLeft].image, &column_pairs_[kLeft]);
    InterleaveColumnPairs(stats_[kRight].image, &column_pairs_[kRight]);
    column_pairs_ready_ = true;
  }
  std::int32_t pair_weights[kMaxWindow * 6];
  if (by_pairs) PairWeights(patch, window_, pair_weights);
  // The line's row at each column, rounded, once per search rather than once per column and row
  // of the band: the rows' interval scans below evaluated it (a division and a floor) up to a
  // hundred times a row, a fifth of a calibrated map's time.
  int* line_row = nullptr;
  if (!level_line) {
    if (line_rows_.size() < static_cast<std::size_t>(col_hi - col_lo + 1)) line_rows_.resize(col_hi - col_lo + 1);
    line_row = line_rows_.data() - col_lo;
    for (int c = col_lo; c <= col_hi; ++c) line_row[c] = FloorToInt(band.line.RowAt(c) + 0.5);
  }
  const bool rising = level_line || line_row[col_hi] >= line_row[col_lo];
  int first = col_lo, past = col_lo;  // the in-band columns [first, past) of the last row
  for (int row = row_lo; row <= row_hi; ++row) {
    int c0 = col_lo, c1 = col_hi;
    if (level_line) {
      if (std::abs(static_cast<int>(std::floor(band.line.RowAt(0) + 0.5)) - row) > band.band_rows) continue;
    } else {
      // Columns whose line row rounds to within band_rows of this row. The rounded rows are
      // monotonic in u (every step of their arithmetic is), so those columns form one interval
      // [first, past), whose ends move a little from one row to the next: each is walked from
      // where the last row left it. Columns before it lie below the band's lowest row (a rising
      // line) or above its highest (a falling one), columns after it the other way.
      const int lowest = row - band.band_rows, highest = row + band.band_rows;
      auto before = [&](int c) { return rising ? line_row[c] < lowest : line_row[c] > highest; };
      auto after = [&](int c) { return rising ? line_row[c] > highest : line_row[c] < lowest; };
      while (first > col_lo && !before(first - 1)) --first;
      while (first <= col_hi && before(first)) ++first;
      if (past < first) past = first;
      while (past > first && after(past - 1)) --past;
      while (past <= col_hi && !after(past)) ++past;
      c0 = first;
      c1 = past - 1;
      if (c0 > c1) continue;
    }
    for (int start = c0; start <= c1; start += kMaxSpan) {
      const int n = std::min(kMaxSpan, c1 - start + 1);
      // Groups of eight, but a remainder of fewer than four (the growth's short searches) one
      // candidate at a time, which is cheaper for so few.
      const int grouped = by_pairs ? (n / 8 + (n % 8 >= 4)) * 8 : 0;
      if (grouped > 0) {
        DotCandidatesPairsAvx2(pair_weights, window_,
                               column_pairs_[other].data() + static_cast<std::size_t>(row - half_) * b.image.step +
                                   (start - half_),
                               b.image.step, grouped, acc);
      }
      if (grouped < n) {
        DotCandidates(patch, window_, b.image.ptr<unsigned char>(row - half_) + (start + grouped - half_),
                      b.image.step, n - grouped, acc + grouped);
      }
      const float* inv_b = b.inv_sqrt_var.data() + static_cast<std::size_t>(row) * width_ + start;
      int row_best = -1;
      float row_best_score = best_score;
      // A flat candidate window scores 0 * anything = 0: never above a real match's threshold.
      int k = have_avx2 ? ScoreRowAvx2(acc, inv_a, inv_b, n, best_score, scores, &row_best) : 0;
      if (row_best >= 0) row_best_score = scores[row_best];
      for (; k < n; ++k) {
        scores[k] = static_cast<float>(acc[k]) * inv_a * inv_b[k];
        if (scores[k] > row_best_score) {
          row_best_score = scores[k];
          row_best = k;
        }
      }
      best.candidates += n;
      if (runner_up) {
        // Runner-up against this span's best, then against the overall best.
        const int centre = row_best >= 0 ? row_best : -100;
        for (int k = 0; k < n; ++k) {
          if (std::abs(k - centre) > 1) second = std::max(second, scores[k]);
        }
        if (row_best >= 0 && (std::abs(best_u - (start + row_best)) > 1 || std::abs(best_v - row) > 1)) {
          second = std::max(second, best_score);
        }
      }
      if (row_best >= 0) {
        best_score = row_best_score;
        best_u = start + row_best;
        best_v = row;
        if (subpixel) {
          std::copy(scores, scores + n, best_row_scores);
          best_row_start = start;
          best_row_count = n;
        }
      }
    }
  }
  if (best_score < -1.5f) return best;
  best.found = true;
  best.u = best_u;
  best.v = best_v;
  best.score = best_score;
  best.runner_up = second;
  best.u_sub = static_cast<float>(best_u);
  best.v_sub = static_cast<float>(best_v);
  if (subpixel) FitSubpixel(patch, inv_a, other, band, best_row_scores, best_row_start, best_row_count, &best);
  return best;
}

void NccMatcher::FitSubpixel(const std::int16_t* patch, float inv_a, Side other, const SearchBand& band,
                             const float* row_scores, int row_start, int row_count, NccMatch* best) const {
  // Neighbours along the row come from the scores already computed when they were candidates.
  auto row_score = [&](int uu) {
    const int k = uu - row_start;
    return k >= 0 && k < row_count ? row_scores[k] : ScoreWithPatch(patch, inv_a, other, uu, best->v);
  };
  const float left = row_score(best->u - 1), right = row_score(best->u + 1);
  if (left > -1.0f && right > -1.0f) {
    best->u_sub += ParabolaOffset(left, best->score, right);
    best->sharpness = 2.0f * best->score - left - right;
  }
  if (band.band_rows > 0 || band.max_row_offset > 0) {
    const float up = ScoreWithPatch(patch, inv_a, other, best->u, best->v - 1);
    const float down = ScoreWithPatch(patch, inv_a, other, best->u, best->v + 1);
    if (up > -1.0f && down > -1.0f) best->v_sub += ParabolaOffset(up, best->score, down);
  }
}

}  // namespace rover
