#include "rover_server/perception/haar_wavelet.h"

#include <cmath>
#include <cstdlib>

#include <opencv2/core.hpp>

namespace rover {

namespace {

// Integer block sums: at level 1 the "approximation" of a pixel is the pixel; at deeper levels it
// is the sum of the 4^(l-1) pixels it covers, so coefficient = (signed block sum) / 2^l exactly.
// Thresholds scale the same way, which keeps everything in integers.
void DecomposeLevel(const std::vector<int>& approx, int width, int height, double threshold,
                    int level, HaarLevel* out, std::vector<int>* next) {
  const int w = width / 2, h = height / 2;
  out->width = w;
  out->height = h;
  for (auto& b : out->bits) b.assign(static_cast<std::size_t>(w) * h, 0);
  next->assign(static_cast<std::size_t>(w) * h, 0);
  // coefficient = signed_sum / 2^level; |coefficient| > threshold  <=>  |signed_sum| > threshold * 2^level
  const double limit = threshold * std::ldexp(1.0, level);
  const int ilimit = static_cast<int>(std::floor(limit));
  const bool exact = limit == static_cast<double>(ilimit);
  for (int y = 0; y < h; ++y) {
    const int* top = approx.data() + static_cast<std::size_t>(2 * y) * width;
    const int* bottom = top + width;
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
  int width = gray.cols & ~1, height = gray.rows & ~1;
  std::vector<int>& approx = scratch->approx;
  approx.resize(static_cast<std::size_t>(width) * height);
  for (int y = 0; y < height; ++y) {
    const unsigned char* row = gray.ptr<unsigned char>(y);
    for (int x = 0; x < width; ++x) approx[static_cast<std::size_t>(y) * width + x] = row[x];
  }
  std::vector<int>& next = scratch->next;
  for (int l = 0; l < levels; ++l) {
    DecomposeLevel(approx, width, height, threshold, l + 1, &pyramid.levels[l], &next);
    width = pyramid.levels[l].width;
    height = pyramid.levels[l].height;
    approx.swap(next);
    // The next level needs even dimensions too.
    if ((width & 1) || (height & 1)) {
      const int ew = width & ~1, eh = height & ~1;
      std::vector<int>& cropped = scratch->cropped;
      cropped.resize(static_cast<std::size_t>(ew) * eh);
      for (int y = 0; y < eh; ++y) {
        for (int x = 0; x < ew; ++x) cropped[static_cast<std::size_t>(y) * ew + x] = approx[static_cast<std::size_t>(y) * width + x];
      }
      approx.swap(cropped);
      width = ew;
      height = eh;
    }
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
