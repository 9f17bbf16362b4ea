#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "rover_server/perception/stereo_geometry.h"

namespace rover {

// Where to look in the other image: along an epipolar line, between two columns, within a band of
// rows around the line (thesis 3.1.4: +/-10 rows of the source row, +/-8 columns of slack).
struct SearchBand {
  EpipolarLine line;
  double u_min = 0.0;          // column range of the line to search
  double u_max = 0.0;
  int band_rows = 0;           // rows either side of the line
  int slack_cols = 0;          // columns either side of the column range
  int max_row_offset = 10;     // |v2 - v1| limit
};

struct NccMatch {
  bool found = false;
  int u = 0, v = 0;            // integer position of the best score
  float u_sub = 0.f, v_sub = 0.f;  // after the eq. 3.5 parabola fits (== u, v without subpixel)
  float score = -1.f;          // best zero-mean normalized correlation, in [-1, 1]
  float runner_up = -1.f;      // best score more than one pixel away from the best
  float sharpness = 0.f;       // 2 S - S_col- - S_col+ of the row fit (subpixel only; 0 without it)
  int candidates = 0;          // positions scored
};

// Zero-mean normalized cross-correlation over square windows (thesis eq. 3.2-3.4), searched along
// epipolar bands. Eq. 3.2 as printed divides twice by (2n+1)(2m+1)sqrt(var1 var2); derived from
// first principles the score is
//   sum (I1 - mean1)(I2 - mean2) / sqrt(sum (I1 - mean1)^2 * sum (I2 - mean2)^2),
// which is +1 for identical windows, -1 for inverted ones, and what cv::matchTemplate's
// TM_CCOEFF_NORMED computes. Integer arithmetic throughout; per-pixel window statistics of both
// images are computed once per pair, so a search costs one dot product per candidate.
class NccMatcher {
 public:
  enum Side { kLeft = 0, kRight = 1 };

  // Both images CV_8UC1 of one size; `window` odd and >= 3.
  NccMatcher(const cv::Mat& left, const cv::Mat& right, int window);
  // Recomputes the window statistics for a new pair (the same contract as the constructor),
  // reusing the buffers of the last pair: a matcher kept from frame to frame allocates nothing
  // once the image size settles, where a fresh one touches a few megabytes of new pages.
  void Reset(const cv::Mat& left, const cv::Mat& right);

  // The best match in the other image for pixel (u, v) of `from`. Pixels whose window leaves the
  // image, and windows without variance, are not matched. The runner-up score is tracked only
  // when asked for (it costs a comparison per candidate).
  NccMatch Match(Side from, int u, int v, const SearchBand& band, bool subpixel, bool runner_up = false) const;

  // Matches a run of left pixels on row v, columns us[0] < us[1] < ... (count of them), against
  // the right image along the same row, disparities d in [d_lo, d_hi] (right column u - d);
  // pixel i searches only [d_lo_each[i], d_hi_each[i]] when those are given. For rectified pairs
  // only. Windows of nearby pixels share columns, so a column's products are computed once for
  // the whole run rather than once per window: the same scores as Match(), a fraction of the work
  // when points are dense.
  void MatchRowRun(int v, const int* us, int count, int d_lo, int d_hi, const int* d_lo_each,
                   const int* d_hi_each, bool subpixel, bool runner_up, NccMatch* out) const;

  // The score between pixel (u1, v1) of `from` and (u2, v2) of the other image (-1 when either
  // window leaves its image or has no variance).
  float Score(Side from, int u1, int v1, int u2, int v2) const;

  // The score over a sub-rectangle of the window: offsets [x0, x1] x [y0, y1] from the centres
  // (inclusive, within +-half). -1 when either rectangle leaves its image, -2 when either has
  // less than about one grey level of standard deviation (no evidence either way).
  // For checks on accepted matches, not for searching: it reads the pixels directly.
  float SubWindowScore(Side from, int u1, int v1, int u2, int v2, int x0, int y0, int x1, int y1) const;

  int window() const { return window_; }
  int half() const { return half_; }
  bool Inside(int u, int v) const {
    return u >= half_ && v >= half_ && u < width_ - half_ && v < height_ - half_;
  }

 private:
  struct ImageStats {
    cv::Mat image;                 // CV_8UC1, continuous
    std::vector<std::int32_t> sum;     // window sum per pixel (valid where Inside)
    std::vector<float> inv_sqrt_var;   // 1 / sqrt(w^2 * sum(I^2) - sum(I)^2), 0 without variance
  };
  static void MakeStats(const cv::Mat& image, int window, ImageStats* s);
  // Zero-mean patch (w^2 * I - sum), so its dot product with raw pixels is w^2 * covariance.
  void Patch(const ImageStats& s, int u, int v, std::int16_t* patch) const;
  float ScoreWithPatch(const std::int16_t* patch, float inv_a, Side other, int u2, int v2) const;
  float ScoreWithPatchAt(int u1, int v1, int u2) const;  // left (u1, v1) against right (u2, v1)
  // Eq. 3.5's parabola fits around Match()'s best: along its row from the scores the search kept
  // (row_scores over columns [row_start, row_start + row_count)), across rows when the band
  // spans more than one.
  void FitSubpixel(const std::int16_t* patch, float inv_a, Side other, const SearchBand& band,
                   const float* row_scores, int row_start, int row_count, NccMatch* best) const;

  int window_, half_, width_, height_;
  ImageStats stats_[2];
  alignas(16) std::int16_t lane_mask_[16];  // -1 for lanes inside the window, 0 past it
  // Scratch for MatchRowRun, reused between calls (a matcher serves one thread).
  mutable std::vector<std::int32_t> column_products_;
  // Both padded images' rows interleaved in pairs for the AVX2 column products, built on a
  // frame's first run (rectified pairs only use runs).
  mutable std::vector<std::int32_t> row_pairs_[2];
  mutable bool row_pairs_ready_ = false;
  mutable std::vector<float> run_scores_;
  mutable std::vector<int> line_rows_;  // Match's rounded line row per column of its band
  // Both padded images' pixels paired with their right neighbours, for Match's AVX2 products
  // (calibrated pairs only), built on a frame's first search.
  mutable std::vector<std::int32_t> column_pairs_[2];
  mutable bool column_pairs_ready_ = false;
  mutable std::vector<int> run_leftover_;
};

}  // namespace rover
