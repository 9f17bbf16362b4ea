#pragma once

#include <array>

#include <opencv2/core/mat.hpp>

namespace rover {

// Off-centre correlation windows for the growth pass (TerrainMapOptions.grow_shifted_window_px).
// A window centred one or two pixels inside a rock's outline straddles it: half rock, half the
// ground behind or beside it, which in the right image lies at another offset, so the centred
// window fails the score or the left-right check although the pixel is rock. A window shifted
// towards the rock's interior sees rock alone and matches; its disparity is given to the pixel.

// The eight offsets (dx, dy) tried, each coordinate in {-s, 0, s}, (0, 0) left out.
std::array<std::array<int, 2>, 8> ShiftedWindowOffsets(int s);

// Whether pixel (u, v) of an 8-bit grey image belongs with the window centred at (u + dx,
// v + dy) rather than with the one on the opposite side, centred at (u - dx, v - dy): its grey
// level is strictly nearer the former's mean (windows (2 * half + 1)^2, clipped to the image).
// A shifted window gives its disparity to the centre pixel only when this holds: a soil pixel
// beside a rock has the soil's grey, not the rock's, and would otherwise take the rock's depth
// from a window shifted onto the rock (the "fattening" texture-centroid placement works against).
bool PixelSidesWithShift(const cv::Mat& image, int u, int v, int dx, int dy, int half);

}  // namespace rover
