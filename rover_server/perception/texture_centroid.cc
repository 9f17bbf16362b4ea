#include "rover_server/perception/texture_centroid.h"

#include <algorithm>

namespace rover {

namespace {

// The centroid with horizontal differences weighted by wh and vertical ones by wv. With integer
// weights every sum is an integer held exactly in a double (far below 2^53), so weights (1, 1)
// give TextureCentroidOffset's exact integer result.
bool WeightedTextureCentroid(const cv::Mat& image, int u, int v, int half, double wh, double wv, float* du,
                             float* dv) {
  *du = 0.f;
  *dv = 0.f;
  const int x0 = std::max(1, u - half), x1 = std::min(image.cols - 2, u + half);
  const int y0 = std::max(1, v - half), y1 = std::min(image.rows - 2, v + half);
  // The differences to the four neighbours rather than the central difference: they also see the
  // finest (1 px period) texture, which the central difference cancels.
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
      // Each difference sits half-way between its two pixels, so the moments are kept doubled:
      // an outline's energy then centres on the outline itself, not half a pixel beyond it.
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

}  // namespace

bool TextureCentroidOffset(const cv::Mat& image, int u, int v, int half, float* du, float* dv) {
  return WeightedTextureCentroid(image, u, v, half, 1.0, 1.0, du, dv);
}

bool TextureCentroidOffsetAlong(const cv::Mat& image, int u, int v, int half, double tx, double ty, float* du,
                                float* dv) {
  return WeightedTextureCentroid(image, u, v, half, tx * tx, ty * ty, du, dv);
}

}  // namespace rover
