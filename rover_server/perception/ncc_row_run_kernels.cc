#include "rover_server/perception/ncc_kernels.h"

// The kernels of MatchRowRun(): the column-product tables (any depth, and depth 8 in AVX2 from
// row-pair interleavings) and the eight-point scoring of a depth-8 table.

namespace rover {
namespace ncc_internal {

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

}  // namespace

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

void ColumnProductPrefix(const unsigned char* left, std::size_t stride_l, const unsigned char* right,
                         std::size_t stride_r, int window, int span, int table_depth, std::int32_t* table) {
  switch (table_depth) {
    case 8: ColumnProductPrefixFixed<8>(left, stride_l, right, stride_r, window, span, table); break;
    case 16: ColumnProductPrefixFixed<16>(left, stride_l, right, stride_r, window, span, table); break;
    default: ColumnProductPrefixAny(left, stride_l, right, stride_r, window, span, table_depth, table); break;
  }
}

}  // namespace ncc_internal
}  // namespace rover
