#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "common/status/status.h"

namespace rover {

// A planar calibration target as the command line names it:
//   chessboard:COLSxROWS:SQUARE_M   COLS x ROWS inner corners (cv::findChessboardCorners' size)
//   dots:COLSxROWS:SPACING_M        a symmetric grid of circular dots (the thesis's fixtures),
//                                   light on dark or dark on light
// Target frame: origin at the first corner / dot, x along a row, y down the columns, z into the
// target; points are (c * spacing, r * spacing, 0), row-major, the order OpenCV reports them in.
struct CalibrationPattern {
  enum class Kind { kChessboard, kDotGrid };
  Kind kind = Kind::kChessboard;
  int cols = 9;
  int rows = 6;
  double spacing_m = 0.04;

  cv::Size size() const { return {cols, rows}; }
  int count() const { return cols * rows; }
  std::vector<cv::Point3f> ObjectPoints() const;
  std::string ToString() const;
};

// Parses the forms above; the error says which part is wrong.
StatusOr<CalibrationPattern> ParseCalibrationPattern(const std::string& text);

struct PatternDetectionOptions {
  // Longer image side above which detection runs on a downscaled copy (corners are then refined
  // at full resolution).
  int max_detect_side_px = 1600;
};

// Finds the pattern in an 8-bit grayscale image, every point or none, refined to subpixel.
// Chessboards: cv::findChessboardCornersSB (exhaustive, accuracy), falling back to
// cv::findChessboardCorners + cornerSubPix; dot grids: cv::findCirclesGrid for light and dark
// dots. `why` (optional) says why nothing was found.
std::optional<std::vector<cv::Point2f>> DetectPattern(const cv::Mat& gray, const CalibrationPattern& pattern,
                                                      const PatternDetectionOptions& options,
                                                      std::string* why = nullptr);

// The detector may start a symmetric grid from either end (or, for a square grid, any corner).
// Reorders `points` by the pattern symmetry that best agrees with `reference` (the same target
// seen by the other camera of a near-parallel pair: the offset between the two is then nearly
// uniform), so corresponding indices are the same physical point.
void AlignToReference(const CalibrationPattern& pattern, const std::vector<cv::Point2f>& reference,
                      std::vector<cv::Point2f>* points);

}  // namespace rover
