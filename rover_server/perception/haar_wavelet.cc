#include "rover_server/perception/haar_wavelet.h"

#include <cmath>
#include <cstdlib>

#include <opencv2/core.hpp>

namespace rover {

namespace {

// Integer block sums: at level 1 the "approximation" of a pixel is the pixel; at deeper levels it
// is the sum of the 4^(l-1) pixels it covers, so coefficient = (signed block sum) / 2^l exactly.
// Thresholds scale the same way, which keeps everything in integers. `approx` is read with its
// own row stride (the image itself at level 1, no int copy of it), over the even part of
// width x height: odd trailing rows and columns are skipped rather than cropped away.
template <typename T>
void DecomposeLevel(const T* approx, std::size_t stride, int width, int height, double threshold, int level,
                    HaarLevel* out, std::vector<int>* next) {
  const int w = width / 2, h = height / 2;
  out->width = w;
  out->height = h;
  // Every element is written below: no clearing.
  for (auto& b : out->bits) b.resize(static_cast<std::size_t>(w) * h);
  next->resize(static_cast<std::size_t>(w) * h);
  // coefficient = signed_sum / 2^level; |coefficient| > threshold  <=>  |signed_sum| > threshold * 2^level
  const double limit = threshold * std::ldexp(1.0, level);
  const int ilimit = static_cast<int>(std::floor(limit));
  const bool exact = limit == static_cast<double>(ilimit);
  for (int y = 0; y < h; ++y) {
    const T* top = approx + static_cast<std::size_t>(2 * y) * stride;
    const T* bottom = top + stride;
    unsigned char* hb = out->bits[kHaarH].data() + static_cast<std::size_t>(y) * w;
    unsigned char* vb = out->bits[kHaarV].data() + static_cast<std::size_t>(y) * w;
    unsigned char* db = out->bits[kHaarD].data() + static_cast<std::size_t>(y) * w;
    int* n = next->data() + static_cast<std::size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      const int a = top[2 * x], b = top[2 * x + 1], c = bottom[2 * x], d = bottom[2 * x + 1];
      const int hs = std::abs(a + b - c - d), vs = std::abs(a - b + c - d), ds = std::abs(a - b - c + d);
      // |s| > limit, with limit possibly fractional.
      hb[x] = exact ? hs > ilimit : hs > limit;
      vb[x] = exact ? vs > ilimit : vs > limit;
      db[x] = exact ? ds > ilimit : ds > limit;
      n[x] = a + b + c + d;
    }
  }
}

}  // namespace

HaarPyramid ComputeHaarPyramid(const cv::Mat& gray, int levels, double threshold) {
  HaarPyramid pyramid;
  HaarScratch scratch;
  ComputeHaarPyramid(gray, levels, threshold, &pyramid, &scratch);
  return pyramid;
}

void ComputeHaarPyramid(const cv::Mat& gray, int levels, double threshold, HaarPyramid* out, HaarScratch* scratch) {
  CV_Assert(gray.type() == CV_8UC1 && levels >= 1 && gray.cols >= (1 << levels) && gray.rows >= (1 << levels));
  HaarPyramid& pyramid = *out;
  pyramid.levels.resize(static_cast<std::size_t>(levels));
  DecomposeLevel(gray.ptr<unsigned char>(0), gray.step, gray.cols, gray.rows, threshold, 1, &pyramid.levels[0],
                 &scratch->approx);
  for (int l = 1; l < levels; ++l) {
    // Level l + 1 decomposes level l's block sums, a (width x height) array.
    const HaarLevel& above = pyramid.levels[l - 1];
    DecomposeLevel(scratch->approx.data(), static_cast<std::size_t>(above.width), above.width, above.height, threshold,
                   l + 1, &pyramid.levels[l], &scratch->next);
    scratch->approx.swap(scratch->next);
  }
}

cv::Mat HaarCoefficients(const cv::Mat& gray, int level, HaarChannel channel) {
  CV_Assert(gray.type() == CV_8UC1 && level >= 1);
  cv::Mat approx;
  gray.convertTo(approx, CV_64F);
  cv::Mat detail;
  for (int l = 1; l <= level; ++l) {
    const int w = approx.cols / 2, h = approx.rows / 2;
    cv::Mat ll(h, w, CV_64F);
    detail.create(h, w, CV_64F);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const double a = approx.at<double>(2 * y, 2 * x), b = approx.at<double>(2 * y, 2 * x + 1);
        const double c = approx.at<double>(2 * y + 1, 2 * x), d = approx.at<double>(2 * y + 1, 2 * x + 1);
        ll.at<double>(y, x) = (a + b + c + d) / 2.0;
        const double value = channel == kHaarH ? (a + b - c - d) : channel == kHaarV ? (a - b + c - d) : (a - b - c + d);
        detail.at<double>(y, x) = value / 2.0;
      }
    }
    approx = ll;
  }
  return detail;
}

}  // namespace rover
