#pragma once

// The NCC matcher's SIMD kernels (SSE2, and AVX2 where the CPU has it): window statistics,
// the dot products and scores of Match()'s candidates, and the column-product tables and
// eight-point scoring of MatchRowRun(). Internal to rover_perception. The kernels Match() calls
// per row of a band are inline here (the SSE2 ones) or whole loops behind one call (the AVX2
// ones, which cannot inline into baseline code anyway).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <immintrin.h>

#include <opencv2/core/mat.hpp>

#include "rover_server/perception/ncc_matcher.h"

namespace rover {
namespace ncc_internal {

constexpr int kMaxWindow = 11;  // keeps w^2 * 255 within int16 for the zero-mean patch
constexpr int kMaxSpan = 512;  // columns scored at once on one row of a band

// Patches are stored with each row padded to kPatchStride int16 lanes (zeros past the window), so
// one candidate's score is a handful of 8-lane multiply-adds per row.
constexpr int kPatchStride = 16;

// acc[k] = sum over the window of patch[dy][dx] * image[dy][dx + k], for k in [0, n). Reads up to
// kPatchStride - w bytes past each window row; the padded copies of the images make that safe.
// SSE2 only (the x86-64 baseline): pmaddwd does eight products and four adds in one instruction.
template <int kChunks>
inline void DotCandidatesFixed(const std::int16_t* patch, int w, const unsigned char* image, std::size_t stride,
                               int n, std::int32_t* acc) {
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

inline void DotCandidates(const std::int16_t* patch, int w, const unsigned char* image, std::size_t stride, int n,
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
void PairWeights(const std::int16_t* patch, int w, std::int32_t* weights);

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
__attribute__((target("avx2")))
void DotCandidatesPairsAvx2(const std::int32_t* weights, int w, const std::int32_t* pairs, std::size_t stride, int n,
                            std::int32_t* acc);

// Match's scores of one row segment, eight at a time, as its scalar loop computes them
// (float(acc) * inv_a * inv_b): writes scores[0, m) for the largest multiple of eight m <= n and
// returns m, and sets *best to the first k < m whose score is the largest of them when that
// beats `floor` (else leaves it alone), which is where the scalar loop's run of strict
// improvements over `floor` ends. Each lane keeps its own first maximum; the segment's is the
// earliest of the lanes that reach the largest.
__attribute__((target("avx2")))
int ScoreRowAvx2(const std::int32_t* acc, float inv_a, const float* inv_b, int n, float floor, float* scores,
                 int* best);

// pairs[r * stride + x] = padded[r][x] | padded[r][x + 1] << 16 for every pixel of the padded copy
// (its last column pairs with the next row's first, the very last pixel with zero).
__attribute__((target("avx2")))
void InterleaveColumnPairs(const cv::Mat& padded, std::vector<std::int32_t>* pairs);

// Vertex of the parabola through (-1, minus), (0, centre), (+1, plus): thesis eq. 3.5.
inline float ParabolaOffset(float minus, float centre, float plus) {
  const float denominator = 2.0f * (minus + plus - 2.0f * centre);
  if (!(denominator < 0.0f)) return 0.0f;  // not a maximum: keep the integer position
  return std::clamp((minus - plus) / denominator, -0.5f, 0.5f);
}

// Window sums and 1 / sqrt(n * sum(I^2) - sum(I)^2) of every pixel whose window fits the image;
// the rest of each output row is left alone. Vertical window sums per column, slid down the
// image, then horizontal sums of those added directly (independent per output, so they
// vectorize, where a running prefix is one serial chain a row). Squares fit int32:
// 11 * 11 * 255^2 < 2^31. Integer sums, so every clone computes the same values; the AVX2 clone
// has the 32-bit multiplies SSE2 lacks.
// Whichever clone the CPU takes, behind one plain call per image.
void ComputeWindowStats(const unsigned char* image, std::size_t step, int w, int h, int window, std::int32_t* col_sum,
                        std::int32_t* col_sq, std::int32_t* hsum, std::int32_t* hsq, float* var, std::int32_t* sum,
                        float* inv_sqrt_var);

// Depths are rounded up to 8 or 16 where that helps; the extra offsets cost a lane each.
inline int TableDepth(int depth) { return depth <= 8 ? 8 : depth <= 16 ? 16 : depth; }

// table[(x + 1) * depth + j] = table[x * depth + j] + sum_dy left[dy][x] * right[dy][x + j]
// for x in [0, span), for any table depth (ncc_row_run_kernels.cc). Depth 8 with AVX2 goes to
// ColumnProductPrefix8Avx2 directly.
void ColumnProductPrefix(const unsigned char* left, std::size_t stride_l, const unsigned char* right,
                         std::size_t stride_r, int window, int span, int table_depth, std::int32_t* table);

// Interleaves an image's rows in pairs for ColumnProductPrefix8Avx2: out[r * stride + x] =
// image[r][x] | image[r + 1][x] << 16 (16-bit lanes of an int32), for every row r of the padded
// copy but its last, which pairs with zeros.
__attribute__((target("avx2")))
void InterleaveRowPairs(const cv::Mat& padded, std::vector<std::int32_t>* out);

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
                              int span, std::int32_t* table);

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
                      NccMatch* out, int* leftover);

}  // namespace ncc_internal
}  // namespace rover
