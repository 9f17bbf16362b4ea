#include "rover_server/perception/ncc_kernels.h"

#include <cmath>

// The kernels of Match() and of the window statistics: pair weights, eight-candidate dot products
// and scores, column pairs, and the per-pixel window sums and inverse deviations.

namespace rover {
namespace ncc_internal {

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

void ComputeWindowStats(const unsigned char* image, std::size_t step, int w, int h, int window, std::int32_t* col_sum,
                        std::int32_t* col_sq, std::int32_t* hsum, std::int32_t* hsq, float* var, std::int32_t* sum,
                        float* inv_sqrt_var) {
  WindowStats(image, step, w, h, window, col_sum, col_sq, hsum, hsq, var, sum, inv_sqrt_var);
}

}  // namespace ncc_internal
}  // namespace rover
