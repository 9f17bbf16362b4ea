#pragma once

#include <array>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace rover {

// Detail channels of the 2-D Haar decomposition (thesis 3.1.1), named for the structure they
// respond to: H to horizontal edges (intensity changing down the image), V to vertical edges
// (changing across), D to diagonal (checkerboard) structure.
enum HaarChannel { kHaarH = 0, kHaarV = 1, kHaarD = 2 };
inline constexpr int kHaarChannels = 3;

// One level's thresholded detail maps: 1 where |coefficient| > threshold, else 0. Level l has
// (width >> l) x (height >> l) coefficients; coefficient (x, y) covers pixels
// [x << l, (x + 1) << l) x [y << l, (y + 1) << l).
struct HaarLevel {
  int width = 0;
  int height = 0;
  std::array<std::vector<unsigned char>, kHaarChannels> bits;
};

// Orthonormal 2-D Haar pyramid of an 8-bit image, thresholded per the thesis. On a 2x2 block
// [a b; c d] (a top left), the level's coefficients are
//   LL = (a + b + c + d) / 2,  H = (a + b - c - d) / 2,  V = (a - b + c - d) / 2,
//   D = (a - b - c + d) / 2,
// and the next level decomposes LL. The thesis's DecompRC also divides each row by sqrt(length),
// a constant scale that its stated threshold of 4 "based on pixel value" cannot have included
// (no coefficient of an 8-bit image would ever pass it), so it is left out: the threshold applies
// to orthonormal coefficients in grey levels. Odd trailing rows or columns are dropped.
struct HaarPyramid {
  std::vector<HaarLevel> levels;  // levels[0] is level 1
};

// `gray` must be CV_8UC1 with at least 2^levels rows and columns.
HaarPyramid ComputeHaarPyramid(const cv::Mat& gray, int levels, double threshold);
// The same into `out`, reusing its buffers and `scratch`'s (the approximations between levels)
// from the last call: a pipeline that keeps both allocates nothing once the size settles.
struct HaarScratch {
  std::vector<int> approx, next;
};
void ComputeHaarPyramid(const cv::Mat& gray, int levels, double threshold, HaarPyramid* out, HaarScratch* scratch);

// The unthresholded coefficients of one channel at one level (1-based), for tests and pictures.
cv::Mat HaarCoefficients(const cv::Mat& gray, int level, HaarChannel channel);

}  // namespace rover
