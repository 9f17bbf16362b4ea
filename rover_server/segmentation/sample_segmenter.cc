#include "rover_server/segmentation/sample_segmenter.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "rover_server/perception/pixel_locator.h"
#include "rover_server/segmentation/segmentation_options.h"

namespace rover {
namespace {

constexpr double kHalfTurnRad = 3.14159265358979323846;
constexpr double kShapeFactor = 0.6;  // a yard rock's solid over its sphere's (the cache model's)

std::vector<cv::Rect> AdaptationBoxes(const proto::SegmentationOptions& o, int width, int height) {
  std::vector<cv::Rect> boxes;
  for (int i = 0; i + 3 < o.adaptation_fractions_size(); i += 4) {
    const int x0 = static_cast<int>(std::lround(o.adaptation_fractions(i) * width));
    const int y0 = static_cast<int>(std::lround(o.adaptation_fractions(i + 1) * height));
    const int x1 = static_cast<int>(std::lround(o.adaptation_fractions(i + 2) * width));
    const int y1 = static_cast<int>(std::lround(o.adaptation_fractions(i + 3) * height));
    boxes.emplace_back(x0, y0, std::max(1, x1 - x0), std::max(1, y1 - y0));
  }
  return boxes;
}

// The mean of `integral` (cv::integral's CV_64F of an image: the only sum OpenCV takes of 16-bit
// pixels) over rect r, clipped to the image.
double WindowMean(const cv::Mat& integral, cv::Rect r) {
  r &= cv::Rect(0, 0, integral.cols - 1, integral.rows - 1);
  if (r.area() <= 0) return 0.0;
  const double s = integral.at<double>(r.y + r.height, r.x + r.width) - integral.at<double>(r.y, r.x + r.width) -
                   integral.at<double>(r.y + r.height, r.x) + integral.at<double>(r.y, r.x);
  return s / r.area();
}

// Whether a blob's thresholded edges, or its pixels in the outermost grid step, touch the
// workspace's border: a stone inside has its own outline all round inside the border, and its
// windows' skirt (cut back by separate_by_edges_px) stays clear of it.
bool EdgesReachBorder(const SegmentedBlob& b, const SegmentationStages& st, const cv::Rect& ws) {
  const int margin = 2;
  if (b.box.x <= ws.x || b.box.y <= ws.y || b.box.x + b.box.width >= ws.x + ws.width ||
      b.box.y + b.box.height >= ws.y + ws.height) {
    return true;
  }
  for (int y = b.box.y; y < b.box.y + b.box.height; ++y) {
    const int* lrow = st.labels.ptr<int>(y);
    const unsigned char* erow = st.binary_edges.ptr<unsigned char>(y);
    for (int x = b.box.x; x < b.box.x + b.box.width; ++x) {
      if (lrow[x] != b.number || !erow[x]) continue;
      if (x < ws.x + margin || y < ws.y + margin || x >= ws.x + ws.width - margin || y >= ws.y + ws.height - margin) {
        return true;
      }
    }
  }
  return false;
}

}  // namespace

const char* BlobVerdictName(BlobVerdict verdict) {
  switch (verdict) {
    case BlobVerdict::kSample: return "sample";
    case BlobVerdict::kNotLocated: return "not located";
    case BlobVerdict::kTooSmall: return "too small";
    case BlobVerdict::kTooLarge: return "too large";
    case BlobVerdict::kAtBorder: return "at the workspace's border";
  }
  return "?";
}

int Segmentation::sample_count() const {
  return static_cast<int>(std::count_if(blobs.begin(), blobs.end(),
                                        [](const SegmentedBlob& b) { return b.verdict == BlobVerdict::kSample; }));
}

StatusOr<SampleSegmenter> SampleSegmenter::Create(const proto::SegmentationOptions& options,
                                                  const CalibratedGeometry* geometry) {
  if (Status s = ValidateSegmentationOptions(options); !s.ok()) return s;
  if (geometry == nullptr) return Status::Error("segmentation needs the cameras' calibrated geometry");
  const StereoRig& rig = geometry->rig();
  if (rig.T_rover_leftcam.isApprox(Eigen::Isometry3d::Identity())) {
    return Status::Error("the calibration has no camera mount (T_rover_leftcam): the workspace cannot be placed");
  }
  // The workspace's outline on the ground, through the mount and the lens.
  const Eigen::Isometry3d T_cam_rover = rig.T_rover_leftcam.inverse();
  const int w = rig.left.width(), h = rig.left.height();
  double u0 = std::numeric_limits<double>::infinity(), v0 = u0, u1 = -u0, v1 = -u0;
  int inside = 0;
  constexpr int kSamples = 16;
  for (int side = 0; side < 4; ++side) {
    for (int k = 0; k <= kSamples; ++k) {
      const double t = static_cast<double>(k) / kSamples;
      const double x = side < 2 ? options.workspace_x_min_m() + t * (options.workspace_x_max_m() - options.workspace_x_min_m())
                                : (side == 2 ? options.workspace_x_min_m() : options.workspace_x_max_m());
      const double y = side >= 2 ? options.workspace_y_min_m() + t * (options.workspace_y_max_m() - options.workspace_y_min_m())
                                 : (side == 0 ? options.workspace_y_min_m() : options.workspace_y_max_m());
      const Eigen::Vector3d p_cam = T_cam_rover * Eigen::Vector3d(x, y, 0.0);
      if (p_cam.z() <= 0.02) continue;
      const Eigen::Vector2d px = rig.left.Project(p_cam);
      if (!std::isfinite(px.x()) || !std::isfinite(px.y())) continue;
      if (px.x() < 0 || px.y() < 0 || px.x() > w - 1 || px.y() > h - 1) continue;
      ++inside;
      u0 = std::min(u0, px.x());
      u1 = std::max(u1, px.x());
      v0 = std::min(v0, px.y());
      v1 = std::max(v1, px.y());
    }
  }
  if (inside < 4 || u1 - u0 < 4 || v1 - v0 < 4) {
    return Status::Error("the arm's workspace is not in the left camera's view (its outline projects outside the image)");
  }
  const cv::Rect box(cv::Point(static_cast<int>(std::floor(u0)), static_cast<int>(std::floor(v0))),
                     cv::Point(static_cast<int>(std::ceil(u1)) + 1, static_cast<int>(std::ceil(v1)) + 1));
  return SampleSegmenter(options, geometry, box & cv::Rect(0, 0, w, h));
}

SampleSegmenter::SampleSegmenter(const proto::SegmentationOptions& options, const CalibratedGeometry* geometry,
                                 cv::Rect workspace)
    : options_(options), geometry_(geometry), workspace_(workspace) {
  windows_ = {static_cast<int>(options_.level1_window()), static_cast<int>(options_.level2_window())};
  windows_.resize(options_.wavelet_levels());
}

Status SampleSegmenter::CheckImage(const cv::Mat& image, const char* which) const {
  const StereoRig& rig = geometry_->rig();
  if (image.empty()) return Status::Error(std::string("the ") + which + " image is empty");
  if (image.type() != CV_8UC1) return Status::Error(std::string("the ") + which + " image is not 8-bit grey");
  if (image.cols != rig.left.width() || image.rows != rig.left.height()) {
    return Status::Error(std::string("the ") + which + " image is " + std::to_string(image.cols) + "x" +
                         std::to_string(image.rows) + ", the calibration's " + std::to_string(rig.left.width()) + "x" +
                         std::to_string(rig.left.height()));
  }
  return Status::Ok();
}

Status SampleSegmenter::Segment(const cv::Mat& left, const cv::Mat& right, Segmentation* out) {
  const auto start = std::chrono::steady_clock::now();
  if (Status s = CheckImage(right, "right"); !s.ok()) return s;
  if (Status s = SegmentLeft(left, out); !s.ok()) return s;
  Locate(left, right, out);
  out->time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return Status::Ok();
}

Status SampleSegmenter::SegmentLeft(const cv::Mat& left, Segmentation* out) {
  const auto start = std::chrono::steady_clock::now();
  if (Status s = CheckImage(left, "left"); !s.ok()) return s;
  const proto::SegmentationOptions& o = options_;
  const cv::Rect ws = workspace_;
  out->workspace = ws;
  out->blobs.clear();
  out->texture_points = out->kept_points = 0;

  // Saturated or black: nothing in the workspace can be trusted.
  {
    const cv::Mat roi = left(ws);
    const int dark = roi.total() - cv::countNonZero(roi);
    const int bright = cv::countNonZero(roi == 255);
    const double fraction = static_cast<double>(dark + bright) / static_cast<double>(roi.total());
    if (fraction > o.max_saturated_fraction()) {
      char text[160];
      std::snprintf(text, sizeof(text), "the left image is %s: %.0f%% of the workspace's pixels are at 0 or 255",
                    dark >= bright ? "black" : "saturated", 100.0 * fraction);
      return Status::Error(text);
    }
  }

  SegmentationStages& st = out->stages;
  auto reset = [&](cv::Mat& m, int type) {
    m.create(left.size(), type);
    m.setTo(0);
  };
  reset(st.texture_points, CV_8UC1);
  reset(st.raw_edges, CV_16UC1);
  reset(st.binary_edges, CV_8UC1);
  reset(st.kept_points, CV_8UC1);
  reset(st.filled, CV_8UC1);
  reset(st.labels, CV_32SC1);

  // 3.5.1: the ground's signature over the adaptation area, the workspace's points against it.
  ComputeHaarPyramid(left, static_cast<int>(o.wavelet_levels()), o.wavelet_threshold(), &pyramid_, &scratch_);
  field_.Reset(pyramid_, windows_);
  const std::vector<cv::Rect> adaptation = AdaptationBoxes(o, left.cols, left.rows);
  std::vector<PixelBox> boxes;
  for (const cv::Rect& r : adaptation) boxes.push_back({r.x, r.y, r.x + r.width, r.y + r.height});
  const int step = static_cast<int>(o.step_px());
  const TextureSignature ground = o.ground_median() ? MedianSignature(field_, boxes, step) : MeanSignature(field_, boxes, step);
  for (int c = 0; c < 3; ++c) out->ground[c] = ground.channel[c];

  // 3.5.2: edges over the workspace grown by half the edge window (the windows of points at its
  // border) and over the adaptation area.
  const int half = static_cast<int>(o.edge_window_px()) / 2;
  const cv::Rect image_rect(0, 0, left.cols, left.rows);
  cv::Rect edge_area = cv::Rect(ws.x - half, ws.y - half, ws.width + 2 * half, ws.height + 2 * half);
  for (const cv::Rect& r : adaptation) edge_area |= r;
  edge_area &= cv::Rect(0, 0, left.cols - 1, left.rows - 1);  // each pixel needs its right and lower neighbour
  {
    cv::Mat dx, dy;
    cv::absdiff(left(edge_area), left(edge_area + cv::Point(1, 0)), dx);
    cv::absdiff(left(edge_area), left(edge_area + cv::Point(0, 1)), dy);
    cv::Mat sum = st.raw_edges(edge_area);
    cv::add(dx, dy, sum, cv::noArray(), CV_16U);
  }
  cv::integral(st.raw_edges, edge_integral_, CV_64F);
  double edge_total = 0.0, edge_area_px = 0.0;
  for (const cv::Rect& r : adaptation) {
    const cv::Rect c = r & edge_area;
    edge_total += WindowMean(edge_integral_, c) * c.area();
    edge_area_px += c.area();
  }
  out->ground_edginess = edge_area_px > 0 ? edge_total / edge_area_px : 0.0;
  if (!(out->ground_edginess > 0.0)) {
    return Status::Error("the adaptation area has no texture at all (a uniform image): there is no ground to adapt to");
  }
  cv::Mat binary = st.binary_edges(edge_area);
  cv::compare(st.raw_edges(edge_area), o.edge_binary_factor() * out->ground_edginess, binary, cv::CMP_GT);

  // 3.5.1 and 3.5.3 on the grid: texture first, then the edge window.
  const double keep_level = o.edge_keep_factor() * out->ground_edginess;
  const int window = static_cast<int>(o.edge_window_px());
  for (int y = ws.y; y < ws.y + ws.height; y += step) {
    unsigned char* tex_row = st.texture_points.ptr<unsigned char>(y);
    unsigned char* kept_row = st.kept_points.ptr<unsigned char>(y);
    for (int x = ws.x; x < ws.x + ws.width; x += step) {
      float s[kHaarChannels];
      field_.AtFloat(x, y, s);
      const double distance = std::abs(s[0] - ground.channel[0]) + std::abs(s[1] - ground.channel[1]) +
                              std::abs(s[2] - ground.channel[2]);
      if (distance <= o.texture_threshold()) continue;
      tex_row[x] = 255;
      ++out->texture_points;
      if (WindowMean(edge_integral_, cv::Rect(x - half, y - half, window, window)) <= keep_level) continue;
      kept_row[x] = 255;
      ++out->kept_points;
    }
  }

  LabelBlobs(out);
  out->time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return Status::Ok();
}

void SampleSegmenter::LabelBlobs(Segmentation* out) {
  const proto::SegmentationOptions& o = options_;
  const cv::Rect ws = workspace_;
  const int step = static_cast<int>(o.step_px());
  SegmentationStages& st = out->stages;
  // 3.5.4: points a step apart joined (one-pixel gaps filled at the thesis's step of 2), blobs.
  cv::Mat filled = st.filled(ws);
  cv::morphologyEx(st.kept_points(ws), filled, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_RECT, cv::Size(step + 1, step + 1)));
  if (o.separate_by_edges_px() > 0) {
    // Improvement (3.5.6): keep only the filled pixels near a thresholded edge, so the skirt the
    // windows add around each stone, which joins close neighbours, is cut back to the stones.
    cv::Mat near_edges;
    const int r = static_cast<int>(o.separate_by_edges_px());
    cv::dilate(st.binary_edges(ws), near_edges, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
    cv::bitwise_and(filled, near_edges, filled);
  }
  cv::Mat labels = st.labels(ws), stats, centroids;
  const int n = cv::connectedComponentsWithStats(filled, labels, stats, centroids, 8, CV_32S);
  std::vector<int> points(static_cast<std::size_t>(n), 0);
  for (int y = ws.y; y < ws.y + ws.height; y += step) {
    const unsigned char* kept_row = st.kept_points.ptr<unsigned char>(y);
    const int* label_row = st.labels.ptr<int>(y);
    for (int x = ws.x; x < ws.x + ws.width; x += step) {
      if (kept_row[x]) ++points[static_cast<std::size_t>(label_row[x])];
    }
  }
  for (int label = 1; label < n; ++label) {
    SegmentedBlob b;
    b.kept_points = points[static_cast<std::size_t>(label)];
    if (b.kept_points < static_cast<int>(o.min_blob_points())) {
      // Too few points to be a stone: noise, cleared from the labels so overlays match the list.
      cv::Mat mask = labels == label;
      labels.setTo(0, mask);
      continue;
    }
    b.area_px = stats.at<int>(label, cv::CC_STAT_AREA);
    b.box = cv::Rect(stats.at<int>(label, cv::CC_STAT_LEFT) + ws.x, stats.at<int>(label, cv::CC_STAT_TOP) + ws.y,
                     stats.at<int>(label, cv::CC_STAT_WIDTH), stats.at<int>(label, cv::CC_STAT_HEIGHT));
    b.centroid_px = Eigen::Vector2d(centroids.at<double>(label, 0) + ws.x, centroids.at<double>(label, 1) + ws.y);
    b.number = label;
    b.reason = "not located (no right image)";
    out->blobs.push_back(b);
  }
  // Renumber 1..k in label order, so the overlays' numbers have no gaps.
  if (!out->blobs.empty() && out->blobs.back().number != static_cast<int>(out->blobs.size())) {
    std::vector<int> renumber(static_cast<std::size_t>(n), 0);
    for (std::size_t i = 0; i < out->blobs.size(); ++i) {
      renumber[static_cast<std::size_t>(out->blobs[i].number)] = static_cast<int>(i) + 1;
      out->blobs[i].number = static_cast<int>(i) + 1;
    }
    for (int y = 0; y < labels.rows; ++y) {
      int* row = labels.ptr<int>(y);
      for (int x = 0; x < labels.cols; ++x) row[x] = renumber[static_cast<std::size_t>(row[x])];
    }
  }
  for (SegmentedBlob& b : out->blobs) {
    if (o.centroid_from_edges()) {
      // The blob's own thresholded edges: the stone's outline and grain, without the windows' skirt.
      double su = 0, sv = 0, count = 0;
      for (int y = b.box.y; y < b.box.y + b.box.height; ++y) {
        const int* lrow = st.labels.ptr<int>(y);
        const unsigned char* erow = st.binary_edges.ptr<unsigned char>(y);
        for (int x = b.box.x; x < b.box.x + b.box.width; ++x) {
          if (lrow[x] == b.number && erow[x]) su += x, sv += y, ++count;
        }
      }
      if (count > 0) b.centroid_px = Eigen::Vector2d(su / count, sv / count);
    }
    const TextureSignature s = field_.At(static_cast<int>(std::lround(b.centroid_px.x())),
                                         static_cast<int>(std::lround(b.centroid_px.y())));
    for (int c = 0; c < 3; ++c) b.signature[c] = s.channel[c];
  }
}

void SampleSegmenter::Locate(const cv::Mat& left, const cv::Mat& right, Segmentation* out) const {
  const proto::SegmentationOptions& o = options_;
  const StereoRig& rig = geometry_->rig();
  const SegmentationStages& st = out->stages;
  for (SegmentedBlob& b : out->blobs) {
    if (o.reject_border_blobs() && EdgesReachBorder(b, st, out->workspace)) {
      b.verdict = BlobVerdict::kAtBorder;
      b.reason = "reaches in from outside the workspace: its edges run to the border, its size is unknown";
      continue;
    }
    const int u = static_cast<int>(std::lround(b.centroid_px.x())), v = static_cast<int>(std::lround(b.centroid_px.y()));
    StatusOr<PixelFix> fix = LocateClickedPixel(left, right, *geometry_, u, v, o.match_min_score());
    if (!fix.ok()) {
      b.verdict = BlobVerdict::kNotLocated;
      b.reason = "not located: " + fix.status().message();
      continue;
    }
    b.right_px = fix->right_px;
    b.match_score = fix->score;
    b.p_left_m = fix->p_left_m.cast<double>();
    b.p_rover_m = rig.T_rover_leftcam * b.p_left_m;
    const double m = o.workspace_margin_m();
    if (b.p_rover_m.x() < o.workspace_x_min_m() - m || b.p_rover_m.x() > o.workspace_x_max_m() + m ||
        b.p_rover_m.y() < o.workspace_y_min_m() - m || b.p_rover_m.y() > o.workspace_y_max_m() + m ||
        std::abs(b.p_rover_m.z()) > m) {
      char text[200];
      std::snprintf(text, sizeof(text),
                    "not located: the right-image match puts it at (%.2f, %.2f, %.2f) m in the rover frame, outside "
                    "the workspace (a mismatch)",
                    b.p_rover_m.x(), b.p_rover_m.y(), b.p_rover_m.z());
      b.verdict = BlobVerdict::kNotLocated;
      b.reason = text;
      continue;
    }
    b.located = true;
    // Size: the horizontal extent of the blob's thresholded edges, as an angle at the located range.
    int x_lo = std::numeric_limits<int>::max(), x_hi = -1;
    for (int y = b.box.y; y < b.box.y + b.box.height; ++y) {
      const int* lrow = st.labels.ptr<int>(y);
      const unsigned char* erow = st.binary_edges.ptr<unsigned char>(y);
      for (int x = b.box.x; x < b.box.x + b.box.width; ++x) {
        if (lrow[x] == b.number && erow[x]) x_lo = std::min(x_lo, x), x_hi = std::max(x_hi, x);
      }
    }
    if (x_hi < x_lo) x_lo = b.box.x, x_hi = b.box.x + b.box.width - 1;
    const Eigen::Vector3d a = rig.left.Unproject(Eigen::Vector2d(x_lo - 0.5, b.centroid_px.y())).normalized();
    const Eigen::Vector3d c = rig.left.Unproject(Eigen::Vector2d(x_hi + 0.5, b.centroid_px.y())).normalized();
    const double angle = std::acos(std::clamp(a.dot(c), -1.0, 1.0));
    b.diameter_m = angle * b.p_left_m.norm();
    b.volume_m3 = kShapeFactor * kHalfTurnRad / 6.0 * std::pow(b.diameter_m, 3);
    char text[160];
    if (b.diameter_m > o.max_diameter_m()) {
      std::snprintf(text, sizeof(text), "too large to collect: about %.1f cm across (the scoop takes up to %.1f cm)",
                    100 * b.diameter_m, 100 * o.max_diameter_m());
      b.verdict = BlobVerdict::kTooLarge;
      b.reason = text;
    } else if (b.diameter_m < o.min_diameter_m()) {
      std::snprintf(text, sizeof(text), "too small to collect: about %.1f cm across", 100 * b.diameter_m);
      b.verdict = BlobVerdict::kTooSmall;
      b.reason = text;
    } else {
      b.verdict = BlobVerdict::kSample;
      b.reason.clear();
    }
  }
}

}  // namespace rover
