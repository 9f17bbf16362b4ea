#include "rover_server/perception/ncc_matcher.h"

#include <algorithm>
#include <cmath>

#include <immintrin.h>

#include <opencv2/core.hpp>

#include "rover_server/perception/integer_rounding.h"

namespace rover {

namespace {

constexpr int kMaxWindow = 11;  // keeps w^2 * 255 within int16 for the zero-mean patch
constexpr int kMaxSpan = 512;  // columns scored at once on one row of a band

// Patches are stored with each row padded to kPatchStride int16 lanes (zeros past the window), so
// one candidate's score is a handful of 8-lane multiply-adds per row.
constexpr int kPatchStride = 16;

// acc[k] = sum over the window of patch[dy][dx] * image[dy][dx + k], for k in [0, n). Reads up to
// kPatchStride - w bytes past each window row; the padded copies of the images make that safe.
// SSE2 only (the x86-64 baseline): pmaddwd does eight products and four adds in one instruction.
template <int kChunks>
void DotCandidatesFixed(const std::int16_t* patch, int w, const unsigned char* image, std::size_t stride, int n,
                        std::int32_t* acc) {
  const __m128i zero = _mm_setzero_si128();
  constexpr int chunks = kChunks;
  for (int k = 0; k < n; ++k) {
    __m128i sum = _mm_setzero_si128();
    const unsigned char* row = image + k;
    for (int dy = 0; dy < w; ++dy, row += stride) {
      for (int c = 0; c < chunks; ++c) {
        const __m128i pixels = _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(row + 8 * c)), zero);
        const __m128i weights = _mm_loadu_si128(reinterpret_cast<const __m128i*>(patch + dy * kPatchStride + 8 * c));
        sum = _mm_add_epi32(sum, _mm_madd_epi16(pixels, weights));
      }
    }
    sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(1, 0, 3, 2)));
    sum = _mm_add_epi32(sum, _mm_shuffle_epi32(sum, _MM_SHUFFLE(2, 3, 0, 1)));
    acc[k] = _mm_cvtsi128_si32(sum);
  }
}

void DotCandidates(const std::int16_t* patch, int w, const unsigned char* image, std::size_t stride, int n,
                   std::int32_t* acc) {
  if (w > 8) {
    DotCandidatesFixed<2>(patch, w, image, stride, n, acc);
  } else {
    DotCandidatesFixed<1>(patch, w, image, stride, n, acc);
  }
}

// out[0..15] = a[i] | b[i] << 16 (16-bit lanes of an int32) for i = 0..15: two byte rows'
// pixels paired for pmaddwd; b null pairs a with zeros.
__attribute__((target("avx2"))) inline void InterleaveBlock(const unsigned char* a, const unsigned char* b,
                                                            std::int32_t* out) {
  const __m128i ra = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a));
  const __m128i rb = b ? _mm_loadu_si128(reinterpret_cast<const __m128i*>(b)) : _mm_setzero_si128();
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out), _mm256_cvtepu8_epi16(_mm_unpacklo_epi8(ra, rb)));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + 8), _mm256_cvtepu8_epi16(_mm_unpackhi_epi8(ra, rb)));
}

// A window's zero-mean patch (Patch()) as the weights of DotCandidatesPairsAvx2: for each row dy
// and tap pair p, patch[dy][2p] | patch[dy][2p + 1] << 16 (the lanes past the window are zero).
void PairWeights(const std::int16_t* patch, int w, std::int32_t* weights) {
  const int taps = (w + 1) / 2;
  for (int dy = 0; dy < w; ++dy) {
    for (int p = 0; p < taps; ++p) {
      const std::uint32_t low = static_cast<std::uint16_t>(patch[dy * kPatchStride + 2 * p]);
      const std::uint32_t high = static_cast<std::uint16_t>(patch[dy * kPatchStride + 2 * p + 1]);
      weights[dy * taps + p] = static_cast<std::int32_t>(low | high << 16);
    }
  }
}

// acc[k] for k in [0, n), as DotCandidates computes it, eight candidates at a time from the
// image's column pairs (InterleaveColumnPairs: pairs[x] = image[x] | image[x + 1] << 16): one
// pmaddwd of eight candidates' pixel pairs at taps (x, x + 1) against that tap pair's weights
// (PairWeights) gives their two products each, so a window row costs (w + 1) / 2 loads and
// multiply-adds for eight candidates, where DotCandidates spends a load, an unpack and a
// multiply-add a row for each (and a horizontal sum). Integer sums: the same values. Writes acc
// up to n rounded up to eight (the extra lanes' sums are of windows past the run, never read), and
// reads the windows of those extra lanes too, plus one pixel past each window (an odd window's
// last pair); Match rounds up by four columns at most, within the padded copies' sixteen spare
// columns.
template <int kTaps>
__attribute__((target("avx2")))
void DotCandidatesPairsFixedAvx2(const std::int32_t* weights, int w, const std::int32_t* pairs, std::size_t stride,
                                 int n, std::int32_t* acc) {
  for (int k = 0; k < n; k += 8) {
    __m256i sum = _mm256_setzero_si256();
    const std::int32_t* row = pairs + k;
    const std::int32_t* row_weights = weights;
    for (int dy = 0; dy < w; ++dy, row += stride, row_weights += kTaps) {
      for (int p = 0; p < kTaps; ++p) {
        const __m256i pixels = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + 2 * p));
        sum = _mm256_add_epi32(sum, _mm256_madd_epi16(pixels, _mm256_set1_epi32(row_weights[p])));
      }
    }
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(acc + k), sum);
  }
}

__attribute__((target("avx2")))
void DotCandidatesPairsAvx2(const std::int32_t* weights, int w, const std::int32_t* pairs, std::size_t stride, int n,
                            std::int32_t* acc) {
  switch ((w + 1) / 2) {
    case 2: DotCandidatesPairsFixedAvx2<2>(weights, w, pairs, stride, n, acc); break;
    case 3: DotCandidatesPairsFixedAvx2<3>(weights, w, pairs, stride, n, acc); break;
    case 4: DotCandidatesPairsFixedAvx2<4>(weights, w, pairs, stride, n, acc); break;
    case 5: DotCandidatesPairsFixedAvx2<5>(weights, w, pairs, stride, n, acc); break;
    default: DotCandidatesPairsFixedAvx2<6>(weights, w, pairs, stride, n, acc); break;
  }
}

// Match's scores of one row segment, eight at a time, as its scalar loop computes them
// (float(acc) * inv_a * inv_b): writes scores[0, m) for the largest multiple of eight m <= n and
// returns m, and sets *best to the first k < m whose score is the largest of them when that
// beats `floor` (else leaves it alone), which is where the scalar loop's run of strict
// improvements over `floor` ends. Each lane keeps its own first maximum; the segment's is the
// earliest of the lanes that reach the largest.
__attribute__((target("avx2")))
int ScoreRowAvx2(const std::int32_t* acc, float inv_a, const float* inv_b, int n, float floor, float* scores,
                 int* best) {
  const int m = n / 8 * 8;
  if (m == 0) return 0;
  const __m256 a = _mm256_set1_ps(inv_a);
  __m256 top = _mm256_set1_ps(-3.0f);
  __m256i top_at = _mm256_setzero_si256();
  __m256i at = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (int k = 0; k < m; k += 8, at = _mm256_add_epi32(at, _mm256_set1_epi32(8))) {
    const __m256 s = _mm256_mul_ps(_mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(acc + k))), a),
                                   _mm256_loadu_ps(inv_b + k));
    _mm256_storeu_ps(scores + k, s);
    const __m256 higher = _mm256_cmp_ps(s, top, _CMP_GT_OQ);
    top = _mm256_blendv_ps(top, s, higher);
    top_at = _mm256_blendv_epi8(top_at, at, _mm256_castps_si256(higher));
  }
  alignas(32) float lane_top[8];
  alignas(32) std::int32_t lane_at[8];
  _mm256_store_ps(lane_top, top);
  _mm256_store_si256(reinterpret_cast<__m256i*>(lane_at), top_at);
  float largest = lane_top[0];
  for (int l = 1; l < 8; ++l) largest = std::max(largest, lane_top[l]);
  if (!(largest > floor)) return m;
  int first = m;
  for (int l = 0; l < 8; ++l) {
    if (lane_top[l] == largest) first = std::min(first, lane_at[l]);
  }
  *best = first;
  return m;
}

// pairs[r * stride + x] = padded[r][x] | padded[r][x + 1] << 16 for every pixel of the padded copy
// (its last column pairs with the next row's first, the very last pixel with zero).
__attribute__((target("avx2")))
void InterleaveColumnPairs(const cv::Mat& padded, std::vector<std::int32_t>* pairs) {
  const std::size_t total = padded.total();
  pairs->resize(total + 16);
  const unsigned char* data = padded.data;
  std::size_t x = 0;
  for (; x + 17 <= total; x += 16) InterleaveBlock(data + x, data + x + 1, pairs->data() + x);
  for (; x < total; ++x) {
    (*pairs)[x] = data[x] | (x + 1 < total ? data[x + 1] : 0) << 16;
  }
}

// Vertex of the parabola through (-1, minus), (0, centre), (+1, plus): thesis eq. 3.5.
float ParabolaOffset(float minus, float centre, float plus) {
  const float denominator = 2.0f * (minus + plus - 2.0f * centre);
  if (!(denominator < 0.0f)) return 0.0f;  // not a maximum: keep the integer position
  return std::clamp((minus - plus) / denominator, -0.5f, 0.5f);
}

}  // namespace

namespace {

// hsum[i] = cs[i] + ... + cs[i + kWindow - 1], the same for hsq over cq. Always inlined into
// WindowStats's clones, so each is vectorized for its target.
template <int kWindow>
inline __attribute__((always_inline)) void HorizontalSums(const std::int32_t* __restrict cs,
                                                          const std::int32_t* __restrict cq, int count,
                                                          std::int32_t* __restrict hsum, std::int32_t* __restrict hsq) {
  for (int i = 0; i < count; ++i) {
    std::int32_t s = 0, q = 0;
    for (int k = 0; k < kWindow; ++k) {
      s += cs[i + k];
      q += cq[i + k];
    }
    hsum[i] = s;
    hsq[i] = q;
  }
}

// out[i] = 1 / sqrt(var[i]) where var[i] > floor, else 0, eight at a time, for the first multiple
// of eight of `count`; returns how many. vsqrtps and vdivps round exactly as the SSE loop's
// forms do, so the same values, at twice the width (the loop was about 40% of WindowStats).
__attribute__((target("avx2")))
int InverseSqrtEightAvx2(const float* var, int count, float floor, float* out) {
  const __m256 floor_var = _mm256_set1_ps(floor), one = _mm256_set1_ps(1.0f);
  int i = 0;
  for (; i + 8 <= count; i += 8) {
    const __m256 v = _mm256_loadu_ps(var + i);
    const __m256 inv = _mm256_div_ps(one, _mm256_sqrt_ps(v));
    _mm256_storeu_ps(out + i, _mm256_and_ps(inv, _mm256_cmp_ps(v, floor_var, _CMP_GT_OQ)));
  }
  return i;
}

// Window sums and 1 / sqrt(n * sum(I^2) - sum(I)^2) of every pixel whose window fits the image;
// the rest of each output row is left alone. Vertical window sums per column, slid down the
// image, then horizontal sums of those added directly (independent per output, so they
// vectorize, where a running prefix is one serial chain a row). Squares fit int32:
// 11 * 11 * 255^2 < 2^31. Integer sums, so every clone computes the same values; the AVX2 clone
// has the 32-bit multiplies SSE2 lacks.
__attribute__((target_clones("avx2", "default")))
void WindowStats(const unsigned char* image, std::size_t step, int w, int h, int window, std::int32_t* col_sum,
                 std::int32_t* col_sq, std::int32_t* __restrict hsum, std::int32_t* __restrict hsq,
                 float* __restrict var, std::int32_t* sum, float* inv_sqrt_var) {
  const int half = window / 2;
  const float n = static_cast<float>(window * window);
  for (int x = 0; x < w; ++x) col_sum[x] = col_sq[x] = 0;
  for (int y = 0; y < h; ++y) {
    const unsigned char* __restrict add = image + static_cast<std::size_t>(y) * step;
    std::int32_t* __restrict cs = col_sum;
    std::int32_t* __restrict cq = col_sq;
    for (int x = 0; x < w; ++x) {
      const std::int32_t a = add[x];
      cs[x] += a;
      cq[x] += a * a;
    }
    if (y >= window) {
      const unsigned char* __restrict drop = image + static_cast<std::size_t>(y - window) * step;
      for (int x = 0; x < w; ++x) {
        const std::int32_t d = drop[x];
        cs[x] -= d;
        cq[x] -= d * d;
      }
    }
    if (y < window - 1) continue;
    const int cy = y - half;
    std::int32_t* __restrict sum_row = sum + static_cast<std::size_t>(cy) * w;
    float* inv_row = inv_sqrt_var + static_cast<std::size_t>(cy) * w;
    const int count = w - window + 1;
    switch (window) {  // the window's taps unrolled: one store per output, not one per tap
      case 3: HorizontalSums<3>(cs, cq, count, hsum, hsq); break;
      case 5: HorizontalSums<5>(cs, cq, count, hsum, hsq); break;
      case 7: HorizontalSums<7>(cs, cq, count, hsum, hsq); break;
      case 9: HorizontalSums<9>(cs, cq, count, hsum, hsq); break;
      default: HorizontalSums<11>(cs, cq, count, hsum, hsq); break;
    }
    for (int i = 0; i < count; ++i) {
      sum_row[i + half] = hsum[i];
      var[i] = n * static_cast<float>(hsq[i]) - static_cast<float>(hsum[i]) * static_cast<float>(hsum[i]);
    }
    // Windows flatter than about one grey level of standard deviation carry no signal. Four at a
    // time by hand: std::sqrt's errno path keeps the compiler from vectorizing, and sqrtps and
    // divps round exactly as their scalar forms do.
    static const bool have_avx2 = __builtin_cpu_supports("avx2");
    int i = have_avx2 ? InverseSqrtEightAvx2(var, count, n * n, inv_row + half) : 0;
    const __m128 floor_var = _mm_set1_ps(n * n), one = _mm_set1_ps(1.0f);
    for (; i + 4 <= count; i += 4) {
      const __m128 v = _mm_loadu_ps(var + i);
      const __m128 inv = _mm_div_ps(one, _mm_sqrt_ps(v));
      _mm_storeu_ps(inv_row + i + half, _mm_and_ps(inv, _mm_cmpgt_ps(v, floor_var)));
    }
    for (; i < count; ++i) inv_row[i + half] = var[i] > n * n ? 1.0f / std::sqrt(var[i]) : 0.0f;
  }
}

}  // namespace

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
  WindowStats(image.data, image.step, w, h, window, col_sum.data(), col_sq.data(), row_sum.data(), row_sq.data(),
              var.data(), s.sum.data(), s.inv_sqrt_var.data());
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
  if (subpixel) {
    // Neighbours along the row come from the scores already computed when they were candidates.
    auto row_score = [&](int uu) {
      const int k = uu - best_row_start;
      return k >= 0 && k < best_row_count ? best_row_scores[k] : ScoreWithPatch(patch, inv_a, other, uu, best_v);
    };
    const float left = row_score(best_u - 1), right = row_score(best_u + 1);
    if (left > -1.0f && right > -1.0f) {
      best.u_sub += ParabolaOffset(left, best_score, right);
      best.sharpness = 2.0f * best_score - left - right;
    }
    if (band.band_rows > 0 || band.max_row_offset > 0) {
      const float up = ScoreWithPatch(patch, inv_a, other, best_u, best_v - 1);
      const float down = ScoreWithPatch(patch, inv_a, other, best_u, best_v + 1);
      if (up > -1.0f && down > -1.0f) best.v_sub += ParabolaOffset(up, best_score, down);
    }
  }
  return best;
}

namespace {

// table[(x + 1) * depth + j] = table[x * depth + j] + sum_dy left[dy][x] * right[dy][x + j]
// for x in [0, span): running sums over columns of the column products at each right offset j
// (disparity d_hi - j), laid out x-major so one window's cross terms for every disparity are the
// difference of two contiguous rows. The inner loop runs over j, contiguous in the right image;
// fixed depths unroll into whole vectors, and target_clones adds an AVX2 build picked at load
// time.
template <int kDepth>
__attribute__((target_clones("avx2", "default")))
void ColumnProductPrefixFixed(const unsigned char* left, std::size_t stride_l, const unsigned char* right,
                              std::size_t stride_r, int window, int span, std::int32_t* __restrict table) {
  for (int j = 0; j < kDepth; ++j) table[j] = 0;
  for (int x = 0; x < span; ++x) {
    std::int32_t column[kDepth] = {};
    for (int dy = 0; dy < window; ++dy) {
      const std::int32_t l = left[dy * stride_l + x];
      const unsigned char* __restrict r = right + dy * stride_r + x;
      for (int j = 0; j < kDepth; ++j) column[j] += l * static_cast<std::int32_t>(r[j]);
    }
    const std::int32_t* __restrict previous = table + static_cast<std::size_t>(x) * kDepth;
    std::int32_t* __restrict out = table + static_cast<std::size_t>(x + 1) * kDepth;
    for (int j = 0; j < kDepth; ++j) out[j] = previous[j] + column[j];
  }
}

__attribute__((target_clones("avx2", "default")))
void ColumnProductPrefixAny(const unsigned char* left, std::size_t stride_l, const unsigned char* right,
                            std::size_t stride_r, int window, int span, int depth, std::int32_t* __restrict table) {
  for (int j = 0; j < depth; ++j) table[j] = 0;
  std::int32_t column[1024];
  for (int x = 0; x < span; ++x) {
    for (int j = 0; j < depth; ++j) column[j] = 0;
    for (int dy = 0; dy < window; ++dy) {
      const std::int32_t l = left[dy * stride_l + x];
      const unsigned char* __restrict r = right + dy * stride_r + x;
      for (int j = 0; j < depth; ++j) column[j] += l * static_cast<std::int32_t>(r[j]);
    }
    const std::int32_t* __restrict previous = table + static_cast<std::size_t>(x) * depth;
    std::int32_t* __restrict out = table + static_cast<std::size_t>(x + 1) * depth;
    for (int j = 0; j < depth; ++j) out[j] = previous[j] + column[j];
  }
}

// Interleaves an image's rows in pairs for ColumnProductPrefix8Avx2: out[r * stride + x] =
// image[r][x] | image[r + 1][x] << 16 (16-bit lanes of an int32), for every row r of the padded
// copy but its last, which pairs with zeros.
__attribute__((target("avx2")))
void InterleaveRowPairs(const cv::Mat& padded, std::vector<std::int32_t>* out) {
  const int rows = padded.rows, stride = static_cast<int>(padded.step);
  // Blocks of 16 up to the stride, plus slack for the last row's final block and for
  // ColumnProductPrefix8Avx2's reads a little past a run's last column.
  out->resize(static_cast<std::size_t>(rows) * stride + 64);
  for (int r = 0; r < rows; ++r) {
    const unsigned char* a = padded.ptr<unsigned char>(r);
    const unsigned char* b = r + 1 < rows ? padded.ptr<unsigned char>(r + 1) : nullptr;
    std::int32_t* dst = out->data() + static_cast<std::size_t>(r) * stride;
    for (int x = 0; x + 16 <= stride; x += 16) InterleaveBlock(a + x, b ? b + x : nullptr, dst + x);
  }
}

// Transposes eight rows of eight int32 (r[j] lane c) into columns (r[c] lane j).
__attribute__((target("avx2"))) inline void Transpose8x8(__m256i r[8]) {
  __m256 t[8], u[8];
  for (int k = 0; k < 4; ++k) {
    t[2 * k] = _mm256_castsi256_ps(_mm256_unpacklo_epi32(r[2 * k], r[2 * k + 1]));
    t[2 * k + 1] = _mm256_castsi256_ps(_mm256_unpackhi_epi32(r[2 * k], r[2 * k + 1]));
  }
  for (int k = 0; k < 2; ++k) {
    u[4 * k] = _mm256_shuffle_ps(t[4 * k], t[4 * k + 2], _MM_SHUFFLE(1, 0, 1, 0));
    u[4 * k + 1] = _mm256_shuffle_ps(t[4 * k], t[4 * k + 2], _MM_SHUFFLE(3, 2, 3, 2));
    u[4 * k + 2] = _mm256_shuffle_ps(t[4 * k + 1], t[4 * k + 3], _MM_SHUFFLE(1, 0, 1, 0));
    u[4 * k + 3] = _mm256_shuffle_ps(t[4 * k + 1], t[4 * k + 3], _MM_SHUFFLE(3, 2, 3, 2));
  }
  for (int k = 0; k < 4; ++k) {
    r[k] = _mm256_castps_si256(_mm256_permute2f128_ps(u[k], u[k + 4], 0x20));
    r[k + 4] = _mm256_castps_si256(_mm256_permute2f128_ps(u[k], u[k + 4], 0x31));
  }
}

// acc[j] += the eight columns' pair products at right offset j, for j = 0..7.
__attribute__((target("avx2"))) inline void AddPairProducts(__m256i l, const std::int32_t* right, __m256i acc[8]) {
  for (int j = 0; j < 8; ++j) {
    const __m256i r = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(right + j));
    acc[j] = _mm256_add_epi32(acc[j], _mm256_madd_epi16(l, r));
  }
}

// Depth 8 in AVX2 by hand, eight columns at a time, from both images' row-pair interleavings
// (InterleaveRowPairs): one pmaddwd of a left pair (l0, l1) against a right pair (r0, r1) gives
// l0 * r0 + l1 * r1 (exact: at most 2 * 255^2) for eight columns, and right offset j is the right
// pairs read j columns on, so eight columns' products at all eight offsets cost one load and one
// pmaddwd per row pair and offset. An odd window's last row takes its left pair's low half only.
// An 8x8 transpose turns the offset-major sums into the table's column-major rows. Broadcasting
// each left pixel across the offsets instead (one column at a time) cost about 90 instructions a
// column. `left` and `right` point at the window's top row and first column (right: minus d_hi),
// `stride` the pair images' row stride.
__attribute__((target("avx2")))
void ColumnProductPrefix8Avx2(const std::int32_t* left, const std::int32_t* right, std::size_t stride, int window,
                              int span, std::int32_t* table) {
  const int full_pairs = window / 2;
  const bool odd = window % 2 == 1;
  const __m256i low_half = _mm256_set1_epi32(0xffff);
  __m256i running = _mm256_setzero_si256();
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(table), running);
  for (int xb = 0; xb < span; xb += 8) {
    __m256i acc[8];
    for (int j = 0; j < 8; ++j) acc[j] = _mm256_setzero_si256();
    for (int p = 0; p < full_pairs; ++p) {
      const __m256i l = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(left + 2 * p * stride + xb));
      AddPairProducts(l, right + 2 * p * stride + xb, acc);
    }
    if (odd) {
      const __m256i l = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(left + (window - 1) * stride + xb));
      AddPairProducts(_mm256_and_si256(l, low_half), right + (window - 1) * stride + xb, acc);
    }
    Transpose8x8(acc);  // acc[c]: column xb + c's products at offsets 0..7
    // Columns past the span (the last block's) hold products of the next pixels, never stored.
    const int columns = std::min(8, span - xb);
    for (int c = 0; c < columns; ++c) {
      running = _mm256_add_epi32(running, acc[c]);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(table + static_cast<std::size_t>(xb + c + 1) * 8), running);
    }
  }
}

// MatchRowRun's points for a table of depth 8, eight points at a time, in one AVX2 function so that
// nothing crosses a call per point (every XMM register is caller-saved). Each point's eight scores
// (offsets j = 0..7 of the table, disparities d_hi - j) are computed along a vector as the scalar
// loop computes them (int32 covariance, then float(covariance) * il * inv_r: the same values);
// a transpose then puts the eight points side by side, so the best, its offset, the runner-up and
// the parabola's neighbours are found for all eight with vertical compares and blends. Reducing
// each point's own vector instead (two horizontal maxima, a movemask and a bit scan, then the
// neighbours' branches) was one long dependency chain a point. The same results as the scalar
// path: ties go to the largest offset (the smallest disparity), as its first strict maximum over
// rising disparities does; the runner-up is the best more than one offset away (-2 if none). The
// points it cannot finish (a window within eight columns of the image edge, or a parabola
// neighbour outside the table) are listed in `leftover` for the scalar path, and their `out`
// entries are left untouched; every other entry is written. Returns how many.
__attribute__((target("avx2")))
int MatchRunEightAvx2(int v, const int* us, int count, int d_lo, int d_hi, const int* d_lo_each, const int* d_hi_each,
                      bool subpixel, bool runner_up, int half, int width, int x0, const std::int32_t* table,
                      const std::int32_t* sum_l, const float* inv_l, const std::int32_t* sum_r, const float* inv_r,
                      NccMatch* out, int* leftover) {
  const __m256i n = _mm256_set1_epi32((2 * half + 1) * (2 * half + 1));
  const __m256 low = _mm256_set1_ps(-3.0f), minus_one = _mm256_set1_ps(-1.0f);
  const __m256i one = _mm256_set1_epi32(1), all = _mm256_set1_epi32(-1);
  int left_over = 0;
  for (int base = 0; base < count; base += 8) {
    // Per point c of the group: its scores at the eight offsets, its own offsets [j_lo, j_hi]
    // (empty when it is not scored here), its column, and which offsets' right windows are flat.
    alignas(32) float block[8][8];
    alignas(32) std::int32_t j_lo[8], j_hi[8], column[8], flat[8];
    const int group = std::min(8, count - base);
    int left_bits = 0;  // the group's points listed in `leftover`
    for (int c = 0; c < 8; ++c) {
      j_lo[c] = 8;
      j_hi[c] = -1;
      column[c] = 0;
      flat[c] = 0;
      _mm256_store_ps(block[c], low);
      if (c >= group) continue;
      const int i = base + c;
      const int u = us[i];
      const float il = inv_l[u];
      if (il == 0.0f) continue;
      const int lo = std::max(d_lo_each ? d_lo_each[i] : d_lo, std::max(d_lo, u - (width - 1 - half)));
      const int hi = std::min(d_hi_each ? d_hi_each[i] : d_hi, std::min(d_hi, u - half));
      if (lo > hi) continue;
      if (u - d_hi < 0 || u - d_hi + 8 > width) {
        leftover[left_over++] = i;
        left_bits |= 1 << c;
        continue;
      }
      const std::int32_t* upper = table + static_cast<std::size_t>(u + half + 1 - x0) * 8;
      const std::int32_t* lower = table + static_cast<std::size_t>(u - half - x0) * 8;
      const __m256i cross = _mm256_sub_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(upper)),
                                             _mm256_loadu_si256(reinterpret_cast<const __m256i*>(lower)));
      const __m256i sums = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(sum_r + (u - d_hi)));
      const __m256i covariance =
          _mm256_sub_epi32(_mm256_mullo_epi32(cross, n), _mm256_mullo_epi32(sums, _mm256_set1_epi32(sum_l[u])));
      const __m256 inv = _mm256_loadu_ps(inv_r + (u - d_hi));
      _mm256_store_ps(block[c], _mm256_mul_ps(_mm256_mul_ps(_mm256_cvtepi32_ps(covariance), _mm256_set1_ps(il)), inv));
      flat[c] = _mm256_movemask_ps(_mm256_cmp_ps(inv, _mm256_setzero_ps(), _CMP_EQ_OQ));
      j_lo[c] = d_hi - hi;
      j_hi[c] = d_hi - lo;
      column[c] = u;
    }
    __m256i s[8];  // s[k]: the eight points' scores at offset k
    for (int c = 0; c < 8; ++c) s[c] = _mm256_castps_si256(_mm256_load_ps(block[c]));
    Transpose8x8(s);
    const __m256i lo_v = _mm256_load_si256(reinterpret_cast<const __m256i*>(j_lo));
    const __m256i hi_v = _mm256_load_si256(reinterpret_cast<const __m256i*>(j_hi));
    const __m256i active = _mm256_cmpgt_epi32(_mm256_add_epi32(hi_v, one), lo_v);
    if (_mm256_testz_si256(active, active)) {
      for (int c = 0; c < group; ++c) {
        if (!(left_bits >> c & 1)) out[base + c] = NccMatch();
      }
      continue;
    }
    __m256i own[8];  // offset k within the point's own range
    __m256 top = low;
    for (int k = 0; k < 8; ++k) {
      const __m256i kv = _mm256_set1_epi32(k);
      own[k] = _mm256_andnot_si256(_mm256_cmpgt_epi32(kv, hi_v), _mm256_cmpgt_epi32(_mm256_add_epi32(kv, one), lo_v));
      top = _mm256_max_ps(top, _mm256_blendv_ps(low, _mm256_castsi256_ps(s[k]), _mm256_castsi256_ps(own[k])));
    }
    __m256i j = all;  // the best's offset: the last of the ties
    for (int k = 0; k < 8; ++k) {
      const __m256 tie = _mm256_and_ps(_mm256_cmp_ps(_mm256_castsi256_ps(s[k]), top, _CMP_EQ_OQ), _mm256_castsi256_ps(own[k]));
      j = _mm256_blendv_epi8(j, _mm256_set1_epi32(k), _mm256_castps_si256(tie));
    }
    __m256 second = low;
    for (int k = 0; k < 8; ++k) {
      // Near the best: j - k + 1 in [0, 2].
      const __m256i t = _mm256_add_epi32(_mm256_sub_epi32(j, _mm256_set1_epi32(k)), one);
      const __m256i near = _mm256_and_si256(_mm256_cmpgt_epi32(t, all), _mm256_cmpgt_epi32(_mm256_set1_epi32(3), t));
      const __m256i far = _mm256_andnot_si256(near, own[k]);
      second = _mm256_max_ps(second, _mm256_blendv_ps(low, _mm256_castsi256_ps(s[k]), _mm256_castsi256_ps(far)));
    }
    second = _mm256_blendv_ps(second, _mm256_set1_ps(-2.0f), _mm256_cmp_ps(second, _mm256_set1_ps(-2.5f), _CMP_LT_OQ));

    __m256i finished = active;
    __m256 u_sub = _mm256_cvtepi32_ps(
        _mm256_sub_epi32(_mm256_load_si256(reinterpret_cast<const __m256i*>(column)),
                         _mm256_sub_epi32(_mm256_set1_epi32(d_hi), j)));  // u - d_best, d_best = d_hi - j
    __m256 sharpness = _mm256_setzero_ps();
    if (subpixel) {
      // Eq. 3.5's neighbours: disparity d_best + 1 is offset j - 1, d_best - 1 offset j + 1. Inside
      // the point's own range they are its scores. Outside it the scalar path scores them as
      // Score() does: -1 off the image or without variance, else the table's value when it holds
      // that offset (the point is left over when it does not).
      const __m256i u_v = _mm256_load_si256(reinterpret_cast<const __m256i*>(column));
      const __m256i flat_v = _mm256_load_si256(reinterpret_cast<const __m256i*>(flat));
      const __m256i edge_lo = _mm256_set1_epi32(half), edge_hi = _mm256_set1_epi32(width - 1 - half);
      auto neighbour = [&](__m256i lane, __m256i is_own, __m256* value, __m256i* unfinished)
                           __attribute__((target("avx2"), always_inline)) {
        __m256 raw = low;
        for (int k = 0; k < 8; ++k) {
          raw = _mm256_blendv_ps(raw, _mm256_castsi256_ps(s[k]),
                                 _mm256_castsi256_ps(_mm256_cmpeq_epi32(lane, _mm256_set1_epi32(k))));
        }
        const __m256i u2 = _mm256_add_epi32(_mm256_sub_epi32(u_v, _mm256_set1_epi32(d_hi)), lane);
        const __m256i off_image = _mm256_or_si256(_mm256_cmpgt_epi32(edge_lo, u2), _mm256_cmpgt_epi32(u2, edge_hi));
        const __m256i outside_table =
            _mm256_or_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), lane), _mm256_cmpgt_epi32(lane, _mm256_set1_epi32(7)));
        // Lanes past the mask's eight bits shift it to zero.
        const __m256i flat_lane = _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_srlv_epi32(flat_v, lane), one), one);
        const __m256i minus_one_here = _mm256_andnot_si256(is_own, _mm256_or_si256(off_image, flat_lane));
        *value = _mm256_blendv_ps(raw, minus_one, _mm256_castsi256_ps(minus_one_here));
        *unfinished = _mm256_andnot_si256(_mm256_or_si256(is_own, off_image), outside_table);
      };
      const __m256i j_minus = _mm256_sub_epi32(j, one), j_plus = _mm256_add_epi32(j, one);
      __m256 minus, plus;
      __m256i unfinished_minus, unfinished_plus;
      neighbour(j_minus, _mm256_cmpgt_epi32(j_minus, _mm256_sub_epi32(lo_v, one)), &minus, &unfinished_minus);
      neighbour(j_plus, _mm256_cmpgt_epi32(_mm256_add_epi32(hi_v, one), j_plus), &plus, &unfinished_plus);
      const __m256i unfinished = _mm256_and_si256(active, _mm256_or_si256(unfinished_minus, unfinished_plus));
      finished = _mm256_andnot_si256(unfinished, active);
      const int unfinished_bits = _mm256_movemask_ps(_mm256_castsi256_ps(unfinished));
      for (int c = 0; c < group; ++c) {
        if (unfinished_bits >> c & 1) leftover[left_over++] = base + c;
      }
      left_bits |= unfinished_bits;
      const __m256 fit = _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(minus, minus_one, _CMP_GT_OQ),
                                                     _mm256_cmp_ps(plus, minus_one, _CMP_GT_OQ)),
                                       _mm256_castsi256_ps(finished));
      // ParabolaOffset and the sharpness, in the scalar forms' order of operations.
      const __m256 two = _mm256_set1_ps(2.0f);
      const __m256 denominator =
          _mm256_mul_ps(two, _mm256_sub_ps(_mm256_add_ps(minus, plus), _mm256_mul_ps(two, top)));
      const __m256 offset = _mm256_min_ps(
          _mm256_max_ps(_mm256_div_ps(_mm256_sub_ps(minus, plus), denominator), _mm256_set1_ps(-0.5f)),
          _mm256_set1_ps(0.5f));
      const __m256 maximum = _mm256_cmp_ps(denominator, _mm256_setzero_ps(), _CMP_LT_OQ);
      u_sub = _mm256_add_ps(u_sub, _mm256_and_ps(_mm256_and_ps(offset, maximum), fit));
      sharpness = _mm256_and_ps(_mm256_sub_ps(_mm256_sub_ps(_mm256_mul_ps(two, top), minus), plus), fit);
    }
    alignas(32) float best_out[8], second_out[8], u_sub_out[8], sharpness_out[8];
    alignas(32) std::int32_t j_out[8];
    _mm256_store_ps(best_out, top);
    _mm256_store_ps(second_out, second);
    _mm256_store_ps(u_sub_out, u_sub);
    _mm256_store_ps(sharpness_out, sharpness);
    _mm256_store_si256(reinterpret_cast<__m256i*>(j_out), j);
    const int finished_bits = _mm256_movemask_ps(_mm256_castsi256_ps(finished));
    for (int c = 0; c < group; ++c) {
      if (!(finished_bits >> c & 1)) {
        if (!(left_bits >> c & 1)) out[base + c] = NccMatch();
        continue;
      }
      NccMatch m;
      m.found = true;
      m.u = column[c] - (d_hi - j_out[c]);
      m.v = v;
      m.score = best_out[c];
      if (runner_up) m.runner_up = second_out[c];
      m.candidates = j_hi[c] - j_lo[c] + 1;
      m.u_sub = u_sub_out[c];
      m.v_sub = static_cast<float>(v);
      m.sharpness = sharpness_out[c];
      out[base + c] = m;
    }
  }
  return left_over;
}

// Depths are rounded up to 8 or 16 where that helps; the extra offsets cost a lane each.
int TableDepth(int depth) { return depth <= 8 ? 8 : depth <= 16 ? 16 : depth; }

// Depth 8 with AVX2 goes to ColumnProductPrefix8Avx2 directly.
void ColumnProductPrefix(const unsigned char* left, std::size_t stride_l, const unsigned char* right,
                         std::size_t stride_r, int window, int span, int table_depth, std::int32_t* table) {
  switch (table_depth) {
    case 8: ColumnProductPrefixFixed<8>(left, stride_l, right, stride_r, window, span, table); break;
    case 16: ColumnProductPrefixFixed<16>(left, stride_l, right, stride_r, window, span, table); break;
    default: ColumnProductPrefixAny(left, stride_l, right, stride_r, window, span, table_depth, table); break;
  }
}

}  // namespace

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
