#include "rover_server/perception/texture_centroid.h"

#include <algorithm>

namespace rover {

bool TextureCentroidOffset(const cv::Mat& image, int u, int v, int half, float* du, float* dv) {
  *du = 0.f;
  *dv = 0.f;
  const int x0 = std::max(1, u - half), x1 = std::min(image.cols - 2, u + half);
  const int y0 = std::max(1, v - half), y1 = std::min(image.rows - 2, v + half);
  // The differences to the four neighbours rather than the central difference: they also see the
  // finest (1 px period) texture, which the central difference cancels. Integers throughout.
  long long energy = 0, moment_u = 0, moment_v = 0;
  for (int y = y0; y <= y1; ++y) {
    const unsigned char* above = image.ptr<unsigned char>(y - 1);
    const unsigned char* row = image.ptr<unsigned char>(y);
    const unsigned char* below = image.ptr<unsigned char>(y + 1);
    for (int x = x0; x <= x1; ++x) {
      const int east = row[x + 1] - row[x], west = row[x] - row[x - 1];
      const int south = below[x] - row[x], north = row[x] - above[x];
      const long long ee = east * east, ew = west * west, es = south * south, en = north * north;
      const long long e = ee + ew + es + en;
      // Each difference sits half-way between its two pixels, so the moments are kept doubled:
      // an outline's energy then centres on the outline itself, not half a pixel beyond it.
      energy += e;
      moment_u += 2 * e * (x - u) + ee - ew;
      moment_v += 2 * e * (y - v) + es - en;
    }
  }
  if (energy == 0) return false;
  *du = static_cast<float>(0.5 * static_cast<double>(moment_u) / static_cast<double>(energy));
  *dv = static_cast<float>(0.5 * static_cast<double>(moment_v) / static_cast<double>(energy));
  return true;
}

bool TextureCentroidOffsetAlong(const cv::Mat& image, int u, int v, int half, double tx, double ty, float* du,
                                float* dv) {
  *du = 0.f;
  *dv = 0.f;
  const double wh = tx * tx, wv = ty * ty;
  const int x0 = std::max(1, u - half), x1 = std::min(image.cols - 2, u + half);
  const int y0 = std::max(1, v - half), y1 = std::min(image.rows - 2, v + half);
  double energy = 0, moment_u = 0, moment_v = 0;
  for (int y = y0; y <= y1; ++y) {
    const unsigned char* above = image.ptr<unsigned char>(y - 1);
    const unsigned char* row = image.ptr<unsigned char>(y);
    const unsigned char* below = image.ptr<unsigned char>(y + 1);
    for (int x = x0; x <= x1; ++x) {
      const int east = row[x + 1] - row[x], west = row[x] - row[x - 1];
      const int south = below[x] - row[x], north = row[x] - above[x];
      const double ee = wh * east * east, ew = wh * west * west, es = wv * south * south, en = wv * north * north;
      const double e = ee + ew + es + en;
      energy += e;
      moment_u += 2 * e * (x - u) + ee - ew;
      moment_v += 2 * e * (y - v) + es - en;
    }
  }
  if (!(energy > 0.0)) return false;
  *du = static_cast<float>(0.5 * moment_u / energy);
  *dv = static_cast<float>(0.5 * moment_v / energy);
  return true;
}

}  // namespace rover
