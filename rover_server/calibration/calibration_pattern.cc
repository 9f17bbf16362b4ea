#include "rover_server/calibration/calibration_pattern.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

namespace rover {
namespace {

bool ParsePositiveInt(const std::string& text, int* out) {
  if (text.empty() || text.size() > 4 || !std::all_of(text.begin(), text.end(), ::isdigit)) return false;
  *out = std::stoi(text);
  return *out > 0;
}

bool AllInside(const std::vector<cv::Point2f>& points, const cv::Size& size) {
  for (const cv::Point2f& p : points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || p.x < -0.5f || p.y < -0.5f || p.x > size.width - 0.5f ||
        p.y > size.height - 0.5f) {
      return false;
    }
  }
  return true;
}

// cornerSubPix with a window per corner sized from its nearest grid neighbour: one window for the
// whole board would straddle neighbouring corners where a wide lens squeezes the periphery, and
// be needlessly small at the centre.
void RefineCorners(const cv::Mat& image, const cv::Size& pattern, double window_fraction, int max_half,
                   std::vector<cv::Point2f>* corners) {
  const int cols = pattern.width, rows = pattern.height;
  const std::vector<cv::Point2f> before = *corners;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const auto& [dr, dc] : {std::pair{0, 1}, std::pair{0, -1}, std::pair{1, 0}, std::pair{-1, 0}}) {
        const int rr = r + dr, cc = c + dc;
        if (rr < 0 || cc < 0 || rr >= rows || cc >= cols) continue;
        nearest = std::min(nearest, static_cast<double>(cv::norm(before[rr * cols + cc] - before[r * cols + c])));
      }
      const int half = std::clamp(static_cast<int>(std::lround(window_fraction * nearest)), 2, max_half);
      std::vector<cv::Point2f> one = {before[r * cols + c]};
      cv::cornerSubPix(image, one, cv::Size(half, half), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
      // A refinement that wanders off (a neighbouring corner's saddle, the image border) keeps the
      // detector's own estimate.
      if (cv::norm(one[0] - before[r * cols + c]) < 0.25 * nearest) (*corners)[r * cols + c] = one[0];
    }
  }
}

// A detector occasionally puts one corner on the wrong saddle where the board is seen very
// obliquely through the lens's periphery, and calibration then bends the lens model to fit it
// (one such corner moved a 512x486 calibration's periphery by 30 px with rms still 0.11 px).
// Each point is checked against cubic extrapolation from its row and its column neighbours (or
// interpolation for inner points); the view is dropped when a point is far from every prediction.
// Returns the index of the worst offender, or -1.
int InconsistentGridPoint(const std::vector<cv::Point2f>& p, const cv::Size& pattern, double tolerance) {
  const int cols = pattern.width, rows = pattern.height;
  auto at = [&](int r, int c) { return cv::Point2d(p[r * cols + c]); };
  int worst = -1;
  double worst_ratio = tolerance;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const cv::Point2d q = at(r, c);
      double best = std::numeric_limits<double>::infinity(), spacing = std::numeric_limits<double>::infinity();
      auto consider = [&](const cv::Point2d& predicted, double local_spacing) {
        best = std::min(best, cv::norm(q - predicted));
        spacing = std::min(spacing, local_spacing);
      };
      for (const auto& [dr, dc] : {std::pair{0, 1}, std::pair{1, 0}}) {
        const int n = dr ? rows : cols, i = dr ? r : c;
        auto step = [&](int k) { return dr ? at(r + k, c) : at(r, c + k); };
        if (i >= 1 && i + 1 < n) consider(0.5 * (step(-1) + step(1)), cv::norm(step(1) - step(-1)) / 2);
        if (i >= 3) consider(3 * step(-1) - 3 * step(-2) + step(-3), cv::norm(step(-1) - step(-2)));
        if (i + 3 < n) consider(3 * step(1) - 3 * step(2) + step(3), cv::norm(step(1) - step(2)));
      }
      if (!std::isfinite(best) || !(spacing > 0.0)) continue;
      if (best / spacing > worst_ratio) {
        worst_ratio = best / spacing;
        worst = r * cols + c;
      }
    }
  }
  return worst;
}

std::optional<std::vector<cv::Point2f>> DetectChessboard(const cv::Mat& image, const cv::Size& size,
                                                         std::string* why) {
  // The classic quad detector first: milliseconds, where the sector-based one takes most of a
  // second per image. The sector-based detector (robust to blur, noise and strong distortion)
  // runs only where the classic one fails. Either way the corners get cornerSubPix: on rendered
  // boards through the rover's lens that halves findChessboardCornersSB's own error (0.15 ->
  // 0.075 px rms).
  std::vector<cv::Point2f> corners;
  bool found = cv::findChessboardCorners(image, size, corners,
                                         cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE |
                                             cv::CALIB_CB_FAST_CHECK) &&
               static_cast<int>(corners.size()) == size.area();
  if (!found) {
    corners.clear();
    found = cv::findChessboardCornersSB(image, size, corners,
                                        cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY) &&
            static_cast<int>(corners.size()) == size.area();
  }
  if (!found) {
    if (why) *why = "no " + std::to_string(size.width) + "x" + std::to_string(size.height) + " chessboard found";
    return std::nullopt;
  }
  RefineCorners(image, size, 0.3, 11, &corners);
  return corners;
}

std::optional<std::vector<cv::Point2f>> DetectDots(const cv::Mat& image, const cv::Size& size, std::string* why) {
  cv::SimpleBlobDetector::Params params;
  // Dots seen obliquely through a wide lens are ellipses a few pixels across: keep small,
  // elongated blobs, and let the grid finder reject what is not on the grid.
  params.minArea = 3.0f;
  params.maxArea = static_cast<float>(image.total()) / std::max(4, size.area());
  params.filterByCircularity = false;
  params.filterByInertia = true;
  params.minInertiaRatio = 0.05f;
  params.filterByConvexity = true;
  params.minConvexity = 0.7f;
  params.minDistBetweenBlobs = 1.5f;
  params.minThreshold = 20;
  params.maxThreshold = 235;
  params.thresholdStep = 10;
  for (const unsigned char colour : {255, 0}) {
    params.blobColor = colour;
    std::vector<cv::Point2f> centers;
    for (const int flags : {static_cast<int>(cv::CALIB_CB_SYMMETRIC_GRID),
                            cv::CALIB_CB_SYMMETRIC_GRID | cv::CALIB_CB_CLUSTERING}) {
      centers.clear();
      if (cv::findCirclesGrid(image, size, centers, flags, cv::SimpleBlobDetector::create(params)) &&
          static_cast<int>(centers.size()) == size.area()) {
        return centers;
      }
    }
  }
  if (why) *why = "no " + std::to_string(size.width) + "x" + std::to_string(size.height) + " dot grid found";
  return std::nullopt;
}

}  // namespace

std::vector<cv::Point3f> CalibrationPattern::ObjectPoints() const {
  std::vector<cv::Point3f> points;
  points.reserve(count());
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      points.emplace_back(static_cast<float>(c * spacing_m), static_cast<float>(r * spacing_m), 0.0f);
    }
  }
  return points;
}

std::string CalibrationPattern::ToString() const {
  char text[96];
  std::snprintf(text, sizeof(text), "%s:%dx%d:%g", kind == Kind::kChessboard ? "chessboard" : "dots", cols, rows,
                spacing_m);
  return text;
}

StatusOr<CalibrationPattern> ParseCalibrationPattern(const std::string& text) {
  const std::string usage = "--pattern '" + text + "': expected chessboard:COLSxROWS:SQUARE_M or dots:COLSxROWS:SPACING_M";
  const std::size_t first = text.find(':');
  const std::size_t second = first == std::string::npos ? std::string::npos : text.find(':', first + 1);
  if (second == std::string::npos) return Status::Error(usage);
  CalibrationPattern pattern;
  const std::string kind = text.substr(0, first);
  if (kind == "chessboard") {
    pattern.kind = CalibrationPattern::Kind::kChessboard;
  } else if (kind == "dots" || kind == "circles") {
    pattern.kind = CalibrationPattern::Kind::kDotGrid;
  } else {
    return Status::Error(usage + " ('" + kind + "' is not a pattern kind)");
  }
  const std::string dims = text.substr(first + 1, second - first - 1);
  const std::size_t x = dims.find_first_of("xX");
  if (x == std::string::npos || !ParsePositiveInt(dims.substr(0, x), &pattern.cols) ||
      !ParsePositiveInt(dims.substr(x + 1), &pattern.rows)) {
    return Status::Error(usage + " ('" + dims + "' is not COLSxROWS)");
  }
  if (pattern.cols < 2 || pattern.rows < 2 || pattern.count() < 6) {
    return Status::Error(usage + " (at least 2 x 2 and 6 points)");
  }
  const std::string spacing = text.substr(second + 1);
  try {
    std::size_t used = 0;
    pattern.spacing_m = std::stod(spacing, &used);
    if (used != spacing.size()) throw std::invalid_argument(spacing);
  } catch (const std::exception&) {
    return Status::Error(usage + " ('" + spacing + "' is not a number of metres)");
  }
  if (!(pattern.spacing_m > 0.0 && pattern.spacing_m < 10.0)) {
    return Status::Error(usage + " (the spacing must be in (0, 10) m)");
  }
  return pattern;
}

std::optional<std::vector<cv::Point2f>> DetectPattern(const cv::Mat& gray, const CalibrationPattern& pattern,
                                                      const PatternDetectionOptions& options, std::string* why) {
  if (gray.empty() || gray.type() != CV_8UC1) {
    if (why) *why = "not an 8-bit grayscale image";
    return std::nullopt;
  }
  const int longer = std::max(gray.cols, gray.rows);
  const double scale =
      options.max_detect_side_px > 0 && longer > options.max_detect_side_px
          ? static_cast<double>(options.max_detect_side_px) / longer
          : 1.0;
  cv::Mat search = gray;
  if (scale < 1.0) cv::resize(gray, search, cv::Size(), scale, scale, cv::INTER_AREA);
  std::optional<std::vector<cv::Point2f>> found = pattern.kind == CalibrationPattern::Kind::kChessboard
                                                       ? DetectChessboard(search, pattern.size(), why)
                                                       : DetectDots(search, pattern.size(), why);
  if (!found) return std::nullopt;
  if (scale < 1.0) {
    // Back to full-resolution pixel centres, then refine there: the downscaled search is only
    // accurate to its own pixels.
    for (cv::Point2f& p : *found) {
      p.x = static_cast<float>((p.x + 0.5) / scale - 0.5);
      p.y = static_cast<float>((p.y + 0.5) / scale - 0.5);
    }
    if (pattern.kind == CalibrationPattern::Kind::kChessboard) {
      RefineCorners(gray, pattern.size(), 0.3, 15, &*found);
    }
  }
  if (!AllInside(*found, gray.size())) {
    if (why) *why = "the pattern runs out of the image";
    return std::nullopt;
  }
  if (const int bad = InconsistentGridPoint(*found, pattern.size(), 0.3); bad >= 0) {
    if (why) *why = "point " + std::to_string(bad) + " is inconsistent with its grid neighbours (mis-detected)";
    return std::nullopt;
  }
  return found;
}

void AlignToReference(const CalibrationPattern& pattern, const std::vector<cv::Point2f>& reference,
                      std::vector<cv::Point2f>* points) {
  const int cols = pattern.cols, rows = pattern.rows;
  if (static_cast<int>(reference.size()) != pattern.count() || static_cast<int>(points->size()) != pattern.count()) {
    return;
  }
  // The symmetries of the grid as index maps (r, c) -> source (r', c'): identity and the half turn,
  // plus the quarter turns for a square grid.
  std::vector<std::function<int(int, int)>> maps = {
      [&](int r, int c) { return r * cols + c; },
      [&](int r, int c) { return (rows - 1 - r) * cols + (cols - 1 - c); },
  };
  if (cols == rows) {
    maps.push_back([&](int r, int c) { return c * cols + (rows - 1 - r); });
    maps.push_back([&](int r, int c) { return (cols - 1 - c) * cols + r; });
  }
  double best_spread = std::numeric_limits<double>::infinity();
  std::vector<cv::Point2f> best;
  for (const auto& map : maps) {
    std::vector<cv::Point2f> candidate(points->size());
    cv::Point2d mean(0, 0);
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        candidate[r * cols + c] = (*points)[map(r, c)];
        mean += cv::Point2d(candidate[r * cols + c] - reference[r * cols + c]);
      }
    }
    mean *= 1.0 / candidate.size();
    double spread = 0.0;
    for (std::size_t i = 0; i < candidate.size(); ++i) {
      const cv::Point2d d = cv::Point2d(candidate[i] - reference[i]) - mean;
      spread += d.dot(d);
    }
    if (spread < best_spread) {
      best_spread = spread;
      best = std::move(candidate);
    }
  }
  *points = std::move(best);
}

}  // namespace rover
