#pragma once

#include <opencv2/core/mat.hpp>

#include "proto/perception.pb.h"
#include "rover_server/perception/stereo_geometry.h"

namespace rover {

struct EpipolarRefineOptions {
  int max_iterations = 8;
  // Also estimate a horizontal shear of the right window (the match's shift along the epipolar
  // curve growing with the row within the window): the ground, seen from a rover, is a plane
  // whose disparity grows row by row, which a fronto-parallel window fits only on average.
  bool shear = false;
  // Fail when the refined match ends further than this from where it started along the curve
  // (the correlator's match projected onto the curve): it has left the correlation peak.
  double max_shift_px = 1.5;
};

struct EpipolarRefineResult {
  double u2 = 0.0, v2 = 0.0;  // the refined match, on the epipolar curve
  double shift_px = 0.0;      // along the curve from the start (positive: larger disparity)
  double start_off_curve_px = 0.0;  // how far the correlator's match lay from the curve
  double shear = 0.0;         // px of shift along the curve per row (0 without the option)
  // The fraction of the left window's gradient energy along the curve (sin^2 of the angle
  // between an edge and the curve; about 0.5 for texture without a direction).
  double texture_along = 0.0;
  float score = -1.f;         // zero-mean NCC of the windows at the refined, sheared position
  int iterations = 0;
};

// Gauss-Newton (Lucas-Kanade) refinement of a stereo match along the left pixel's epipolar
// curve: the right window slides along the curve's tangent (and shears, with the option), with
// a gain and an offset for the two cameras' exposures, sampled bilinearly, until the sum of
// squared differences to the left (2 half + 1)^2 window centred on (u1, v1) stops falling.
//
// Why: the correlator scores integer positions over a band of rows around the curve's chord and
// fits parabolas to the scores, which (a) lets a match slide off the curve along an edge whose
// direction is near the epipolar one (a shadow's rim, a smooth ramp), and (b) biases the
// subpixel position when the window's content is slanted (ground). The refined match is on the
// curve by construction, and at the translation that best explains the window's texture.
//
// False (out untouched) when a window leaves its image, the curve is not defined there, the
// texture does not constrain the shift along the curve (a flat window, or an edge parallel to
// the curve), or the fit moved further than options.max_shift_px.
bool RefineAlongEpipolar(const cv::Mat& left, const cv::Mat& right, int u1, int v1, int half,
                         const StereoGeometry& geometry, double u2, double v2, const EpipolarRefineOptions& options,
                         EpipolarRefineResult* out);

// TerrainMapOptions.epipolar_refine_*: the match (*u2, *v2) of left pixel (u1, v1) refined in
// place, with the correlation window; false rejects it (out of reach, no convergence, or too
// little texture along the curve).
bool RefineMatchForOptions(const proto::TerrainMapOptions& options, const cv::Mat& left, const cv::Mat& right,
                           int u1, int v1, const StereoGeometry& geometry, float* u2, float* v2);

}  // namespace rover
