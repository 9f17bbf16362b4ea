// The camera's sensor behind the renderer: automatic gain, noise and 8-bit quantization, and the
// supersampled image's integration into pixels.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "rover_server/sim/render_scene.h"

namespace rover {

namespace {

// Inverse of the standard normal CDF (Acklam's rational approximation, |error| < 1.2e-9).
double InverseNormalCdf(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  constexpr double kLow = 0.02425;
  if (p < kLow) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - kLow) return -InverseNormalCdf(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

// 65536 equiprobable quantiles of N(0, 1): one 16-bit draw per sample, two per mt19937 call.
const std::vector<float>& GaussianQuantiles() {
  static const std::vector<float> table = [] {
    std::vector<float> t(65536);
    for (int k = 0; k < 65536; ++k) t[k] = static_cast<float>(InverseNormalCdf((k + 0.5) / 65536.0));
    return t;
  }();
  return table;
}

}  // namespace

double ExposeImage(const float* radiance, int count, double target_mean_dn, double max_gain, double noise_sigma_dn,
                   std::mt19937& rng, std::uint8_t* out) {
  double gain = max_gain;
  if (target_mean_dn > 0.0 && count > 0) {
    // Four float partial sums (vectorizable; each sums at most a quarter of a megapixel).
    float partial[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    int i = 0;
    for (; i + 3 < count; i += 4) {
      for (int k = 0; k < 4; ++k) partial[k] += radiance[i + k];
    }
    double sum = static_cast<double>(partial[0]) + partial[1] + partial[2] + partial[3];
    for (; i < count; ++i) sum += radiance[i];
    const double mean = sum / count;
    if (mean > 0.0) gain = std::min(max_gain, target_mean_dn / mean);
  }
  const float* gauss = GaussianQuantiles().data();
  const float g = static_cast<float>(gain), sigma = static_cast<float>(noise_sigma_dn);
  auto quantize = [](float v) { return static_cast<std::uint8_t>(std::min(255.0f, std::max(0.0f, v + 0.5f))); };
  int i = 0;
  for (; i + 1 < count; i += 2) {
    const std::uint32_t bits = static_cast<std::uint32_t>(rng());
    out[i] = quantize(radiance[i] * g + sigma * gauss[bits & 0xffffu]);
    out[i + 1] = quantize(radiance[i + 1] * g + sigma * gauss[bits >> 16]);
  }
  if (i < count) out[i] = quantize(radiance[i] * g + sigma * gauss[rng() & 0xffffu]);
  return gain;
}

void BoxDownsample(const float* in, int out_width, int out_height, int n, float* out) {
  const int in_width = out_width * n;
  const float scale = 1.0f / static_cast<float>(n * n);
  for (int y = 0; y < out_height; ++y) {
    for (int x = 0; x < out_width; ++x) {
      float sum = 0.0f;
      for (int j = 0; j < n; ++j) {
        const float* row = in + static_cast<std::size_t>(y * n + j) * in_width + x * n;
        for (int k = 0; k < n; ++k) sum += row[k];
      }
      out[static_cast<std::size_t>(y) * out_width + x] = sum * scale;
    }
  }
}

}  // namespace rover
