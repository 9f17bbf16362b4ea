#pragma once

#include <array>
#include <limits>
#include <vector>

#include "rover_server/perception/haar_wavelet.h"

namespace rover {

// A point's texture signature in (H, V, D) space (thesis eq. 3.1): per channel, the fraction of
// thresholded wavelet coefficients that fire in a window around the point, averaged over levels.
struct TextureSignature {
  std::array<double, kHaarChannels> channel{};  // each in [0, 1]
};

// Window sums of a HaarPyramid's bits, queried in O(1) per point through integral images.
class TextureField {
 public:
  // `windows[l]` is the window side (in coefficients) at level l + 1; the thesis uses 8 and 4,
  // which both span 16x16 pixels.
  TextureField(const HaarPyramid& pyramid, const std::vector<int>& windows);
  TextureField() = default;
  // Rebuilds the field for another pyramid, reusing the integral images' buffers.
  void Reset(const HaarPyramid& pyramid, const std::vector<int>& windows);

  // Eq. 3.1 at image pixel (x, y): for each channel, sum over levels of
  //   (sum of |W| over the n x n window centred on (x >> l, y >> l)) / (n * n),
  // divided by the number of levels. Windows are clipped at the borders (dividing by the clipped
  // area), so border points are not biased towards "smooth".
  TextureSignature At(int x_px, int y_px) const;
  // The same as At() in single precision, for the hot loop of the interest operator.
  void AtFloat(int x_px, int y_px, float out[kHaarChannels]) const;

  int levels() const { return static_cast<int>(levels_.size()); }

 private:
  struct Level {
    int width = 0, height = 0, window = 0;
    float inverse_area = 0.f;  // of an unclipped window
    // (width + 1) x (height + 1) inclusive prefix sums, the channels of an entry side by side
    // (H, V, D, 0) so one vector load fetches a corner of all three.
    std::vector<int> integral;
  };
  std::vector<Level> levels_;
};

// The mean signature over points on a grid (step_px) inside image rectangles assumed to be soil:
// the "ground" texture the interest operator compares against, recomputed every frame.
struct PixelBox {
  int x0, y0, x1, y1;  // half-open
};
// Points whose signature sums over its channels to more than `max_texture` are left out (a rock
// in the patches); with none left the result is zero, a perfectly smooth ground.
TextureSignature MeanSignature(const TextureField& field, const std::vector<PixelBox>& boxes, int step_px,
                               double max_texture = std::numeric_limits<double>::infinity());
// The channel-wise median over the same points: a rock or its shadow covering less than half of
// the patches does not move it, where it drags the mean towards itself.
TextureSignature MedianSignature(const TextureField& field, const std::vector<PixelBox>& boxes, int step_px,
                                 double max_texture = std::numeric_limits<double>::infinity());

}  // namespace rover
