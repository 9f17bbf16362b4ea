#include "rover_server/perception/texture_signature.h"

#include <algorithm>

#include <immintrin.h>

namespace rover {

namespace {

constexpr int kLanes = 4;  // channels per integral entry: H, V, D and a zero

// Calls f(signature) for the field's signature at every step_px-th pixel (rows and columns) of
// each box, the sample both ground signatures are taken over.
template <typename F>
void ForEachBoxSample(const TextureField& field, const std::vector<PixelBox>& boxes, int step_px, F&& f) {
  step_px = std::max(1, step_px);
  for (const PixelBox& box : boxes) {
    for (int y = box.y0; y < box.y1; y += step_px) {
      for (int x = box.x0; x < box.x1; x += step_px) f(field.At(x, y));
    }
  }
}

}  // namespace

TextureField::TextureField(const HaarPyramid& pyramid, const std::vector<int>& windows) { Reset(pyramid, windows); }

void TextureField::Reset(const HaarPyramid& pyramid, const std::vector<int>& windows) {
  const int n = std::min<int>(static_cast<int>(pyramid.levels.size()), static_cast<int>(windows.size()));
  levels_.resize(static_cast<std::size_t>(n));
  for (int l = 0; l < n; ++l) {
    const HaarLevel& in = pyramid.levels[l];
    Level& out = levels_[l];
    out.width = in.width;
    out.height = in.height;
    out.window = std::max(1, windows[l]);
    out.inverse_area = 1.0f / static_cast<float>(out.window * out.window);
    const int stride = in.width + 1;
    // The first row and column are zero; every other entry is written below.
    out.integral.resize(static_cast<std::size_t>(stride) * (in.height + 1) * kLanes);
    std::fill_n(out.integral.data(), static_cast<std::size_t>(stride) * kLanes, 0);
    // The three channels side by side in one pass, one lane each (the fourth stays zero).
    const unsigned char* h_bits = in.bits[kHaarH].data();
    const unsigned char* v_bits = in.bits[kHaarV].data();
    const unsigned char* d_bits = in.bits[kHaarD].data();
    for (int y = 0; y < in.height; ++y) {
      int* row = out.integral.data() + static_cast<std::size_t>(y + 1) * stride * kLanes;
      _mm_storeu_si128(reinterpret_cast<__m128i*>(row), _mm_setzero_si128());
      int* dst = row + kLanes;
      const int* above = dst - static_cast<std::size_t>(stride) * kLanes;
      const std::size_t at = static_cast<std::size_t>(y) * in.width;
      __m128i row_sum = _mm_setzero_si128();
      for (int x = 0; x < in.width; ++x) {
        row_sum = _mm_add_epi32(row_sum, _mm_setr_epi32(h_bits[at + x], v_bits[at + x], d_bits[at + x], 0));
        const __m128i up = _mm_loadu_si128(reinterpret_cast<const __m128i*>(above + x * kLanes));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + x * kLanes), _mm_add_epi32(up, row_sum));
      }
    }
  }
}

TextureSignature TextureField::At(int x_px, int y_px) const {
  TextureSignature signature;
  if (levels_.empty()) return signature;
  for (int l = 0; l < static_cast<int>(levels_.size()); ++l) {
    const Level& level = levels_[l];
    const int cx = x_px >> (l + 1), cy = y_px >> (l + 1);
    const int half = level.window / 2;
    const int x0 = std::clamp(cx - half, 0, level.width), x1 = std::clamp(cx - half + level.window, 0, level.width);
    const int y0 = std::clamp(cy - half, 0, level.height), y1 = std::clamp(cy - half + level.window, 0, level.height);
    const int area = (x1 - x0) * (y1 - y0);
    if (area <= 0) continue;
    const int stride = level.width + 1;
    const int* I = level.integral.data();
    for (int c = 0; c < kHaarChannels; ++c) {
      auto at = [&](int x, int y) { return I[(y * stride + x) * kLanes + c]; };
      const int sum = at(x1, y1) - at(x1, y0) - at(x0, y1) + at(x0, y0);
      signature.channel[c] += static_cast<double>(sum) / area;
    }
  }
  for (double& v : signature.channel) v /= static_cast<double>(levels_.size());
  return signature;
}

void TextureField::AtFloat(int x_px, int y_px, float out[kHaarChannels]) const {
  // Lane by lane the same single-precision operations in the same order as a per-channel loop.
  __m128 total = _mm_setzero_ps();
  for (int l = 0; l < static_cast<int>(levels_.size()); ++l) {
    const Level& level = levels_[l];
    const int half = level.window / 2;
    int x0 = (x_px >> (l + 1)) - half, y0 = (y_px >> (l + 1)) - half;
    int x1 = x0 + level.window, y1 = y0 + level.window;
    float inverse_area = level.inverse_area;
    if (x0 < 0 || y0 < 0 || x1 > level.width || y1 > level.height) {
      x0 = std::clamp(x0, 0, level.width);
      x1 = std::clamp(x1, 0, level.width);
      y0 = std::clamp(y0, 0, level.height);
      y1 = std::clamp(y1, 0, level.height);
      const int area = (x1 - x0) * (y1 - y0);
      if (area <= 0) continue;
      inverse_area = 1.0f / static_cast<float>(area);
    }
    const int stride = level.width + 1;
    const int* I = level.integral.data();
    auto corner = [&](int x, int y) {
      return _mm_loadu_si128(reinterpret_cast<const __m128i*>(I + (y * stride + x) * kLanes));
    };
    const __m128i sum = _mm_add_epi32(_mm_sub_epi32(_mm_sub_epi32(corner(x1, y1), corner(x1, y0)), corner(x0, y1)),
                                      corner(x0, y0));
    total = _mm_add_ps(total, _mm_mul_ps(_mm_cvtepi32_ps(sum), _mm_set1_ps(inverse_area)));
  }
  const float inverse_levels = 1.0f / static_cast<float>(levels_.size());
  alignas(16) float lanes[kLanes];
  _mm_store_ps(lanes, _mm_mul_ps(total, _mm_set1_ps(inverse_levels)));
  for (int c = 0; c < kHaarChannels; ++c) out[c] = lanes[c];
}

namespace {

double TextureSum(const TextureSignature& s) {
  double sum = 0.0;
  for (double c : s.channel) sum += c;
  return sum;
}

}  // namespace

TextureSignature MeanSignature(const TextureField& field, const std::vector<PixelBox>& boxes, int step_px,
                               double max_texture) {
  TextureSignature mean;
  int count = 0;
  ForEachBoxSample(field, boxes, step_px, [&](const TextureSignature& s) {
    if (TextureSum(s) > max_texture) return;
    for (int c = 0; c < kHaarChannels; ++c) mean.channel[c] += s.channel[c];
    ++count;
  });
  if (count > 0) {
    for (double& v : mean.channel) v /= count;
  }
  return mean;
}

TextureSignature MedianSignature(const TextureField& field, const std::vector<PixelBox>& boxes, int step_px,
                                 double max_texture) {
  std::array<std::vector<double>, kHaarChannels> samples;
  ForEachBoxSample(field, boxes, step_px, [&](const TextureSignature& s) {
    if (TextureSum(s) > max_texture) return;
    for (int c = 0; c < kHaarChannels; ++c) samples[c].push_back(s.channel[c]);
  });
  TextureSignature median;
  for (int c = 0; c < kHaarChannels; ++c) {
    std::vector<double>& v = samples[c];
    if (v.empty()) continue;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    median.channel[c] = v[v.size() / 2];
  }
  return median;
}

}  // namespace rover
