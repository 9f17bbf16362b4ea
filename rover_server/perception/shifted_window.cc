#include "rover_server/perception/shifted_window.h"

#include <algorithm>
#include <cmath>

namespace rover {

namespace {

double WindowMean(const cv::Mat& image, int cu, int cv, int half) {
  const int x0 = std::max(0, cu - half), x1 = std::min(image.cols - 1, cu + half);
  const int y0 = std::max(0, cv - half), y1 = std::min(image.rows - 1, cv + half);
  if (x0 > x1 || y0 > y1) return std::nan("");
  long sum = 0;
  for (int y = y0; y <= y1; ++y) {
    const unsigned char* row = image.ptr<unsigned char>(y);
    for (int x = x0; x <= x1; ++x) sum += row[x];
  }
  return static_cast<double>(sum) / ((x1 - x0 + 1) * (y1 - y0 + 1));
}

}  // namespace

std::array<std::array<int, 2>, 8> ShiftedWindowOffsets(int s) {
  return {{{-s, -s}, {0, -s}, {s, -s}, {-s, 0}, {s, 0}, {-s, s}, {0, s}, {s, s}}};
}

bool PixelSidesWithShift(const cv::Mat& image, int u, int v, int dx, int dy, int half) {
  if (u < 0 || v < 0 || u >= image.cols || v >= image.rows) return false;
  const double own = image.at<unsigned char>(v, u);
  const double toward = WindowMean(image, u + dx, v + dy, half);
  const double away = WindowMean(image, u - dx, v - dy, half);
  if (std::isnan(toward)) return false;
  if (std::isnan(away)) return true;
  return std::abs(own - toward) < std::abs(own - away);
}

}  // namespace rover
