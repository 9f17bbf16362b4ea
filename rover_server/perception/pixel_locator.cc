#include "rover_server/perception/pixel_locator.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "rover_server/perception/ncc_matcher.h"

namespace rover {

StatusOr<PixelFix> LocateClickedPixel(const cv::Mat& left, const cv::Mat& right, const CalibratedGeometry& geometry,
                                      int u, int v, double min_score) {
  if (left.empty() || right.empty() || left.size() != right.size() || left.type() != CV_8UC1 || right.type() != CV_8UC1) {
    return Status::Error("the stereo pair must be two 8-bit grey images of one size");
  }
  if (u < 0 || v < 0 || u >= left.cols || v >= left.rows) {
    return Status::Error("pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") is outside the " +
                         std::to_string(left.cols) + "x" + std::to_string(left.rows) + " image");
  }
  const int band_rows = static_cast<int>(std::ceil(geometry.MaxCurveDeviationPx())) + 2;
  std::string why = "pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") is too near the image's edge to correlate";
  for (int window : {7, 9, 11}) {
    const NccMatcher matcher(left, right, window);
    if (!matcher.Inside(u, v)) continue;
    SearchBand band;
    band.line = geometry.RightLineFor(u, v);
    geometry.RightColumnRange(u, v, 0.0, 0.0, &band.u_min, &band.u_max);
    band.band_rows = band_rows;
    band.slack_cols = 2;
    band.max_row_offset = 60;
    const NccMatch m = matcher.Match(NccMatcher::kLeft, u, v, band, true);
    if (!m.found) {
      why = "no match for the pixel in the right image (no texture under it?)";
      continue;
    }
    if (m.score < min_score) {
      char text[96];
      std::snprintf(text, sizeof(text), "the best right-image match scores only %.2f (at least %.2f needed)", m.score,
                    min_score);
      why = text;
      continue;
    }
    SearchBand back;
    back.line = geometry.LeftLineFor(m.u, m.v);
    back.u_min = 0;
    back.u_max = left.cols - 1;
    back.band_rows = band_rows;
    back.slack_cols = 2;
    back.max_row_offset = 60;
    const NccMatch reverse = matcher.Match(NccMatcher::kRight, m.u, m.v, back, false);
    if (!reverse.found || std::abs(reverse.u - u) > 1 || std::abs(reverse.v - v) > 1) {
      why = "the match does not find the clicked pixel again (left-right check)";
      continue;
    }
    PixelFix fix;
    fix.left_px = {u, v};
    fix.right_px = {m.u_sub, m.v_sub};
    fix.score = m.score;
    fix.window_px = window;
    if (!geometry.Triangulate(u, v, m.u_sub, m.v_sub, &fix.p_left_m, &fix.range_sigma_m)) {
      return Status::Error("the rays through the pixel and its match do not meet in front of the cameras");
    }
    return fix;
  }
  return Status::Error(why);
}

}  // namespace rover
