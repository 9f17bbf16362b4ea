#pragma once

#include <opencv2/core/mat.hpp>

namespace rover {

// Where in the (2 * half + 1)^2 window centred on (u, v) of an 8-bit grey image its texture is:
// the centroid of the gradient energy (the squared differences to the four neighbours, each
// placed half-way between its two pixels), as an offset from the centre in pixels, each
// coordinate within [-half - 0.5, half + 0.5]. A correlation window measures the
// depth of what is textured in it, which at a rock's outline over smooth soil is the rock, not
// the centre pixel. Pixels whose differences would leave the image are skipped; a window with
// no gradient at all gives (0, 0) and false.
bool TextureCentroidOffset(const cv::Mat& image, int u, int v, int half, float* du, float* dv);

// The same centroid with the energy weighted by the direction a match measures: horizontal
// differences count tx^2, vertical ones ty^2, (tx, ty) the unit epipolar direction (the cross
// term of a diagonal direction is left out). A stereo match fixes the shift along the epipolar
// line only through the window's gradient along it (Lucas-Kanade's weights), so an edge parallel
// to the line (a shadow's rim across the ground) says nothing about the depth measured and must
// not pull the point towards itself. (1, 1) / sqrt(2) ranks like TextureCentroidOffset.
bool TextureCentroidOffsetAlong(const cv::Mat& image, int u, int v, int half, double tx, double ty, float* du,
                                float* dv);

}  // namespace rover
