#include "rover_server/ground_truth/cross_locator.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "rover_server/ground_truth/sky_calibration.h"

namespace rover {
namespace {


struct TemplatePoint {
  Eigen::Vector2d q_rover;  // on the body top, rover frame
  double value;             // 1 on the cross, 0 on the dark body
};

// Samples over the body top, kept a margin inside its outline so neither the soil nor the body's
// sides (seen obliquely away from the nadir) enter the template.
std::vector<TemplatePoint> MakeTemplate(const proto::CrossLocatorOptions& o, double spacing_m) {
  std::vector<TemplatePoint> points;
  const double margin = 0.02;
  const double half_l = 0.5 * o.body_length_m() - margin, half_w = 0.5 * o.body_width_m() - margin;
  const double bar_half_l = 0.5 * o.cross_bar_length_m(), bar_half_w = 0.5 * o.cross_bar_width_m();
  for (double x = -half_l; x <= half_l + 1e-9; x += spacing_m) {
    for (double y = -half_w; y <= half_w + 1e-9; y += spacing_m) {
      const bool bar = (std::abs(x) <= bar_half_l && std::abs(y) <= bar_half_w) ||
                       (std::abs(y) <= bar_half_l && std::abs(x) <= bar_half_w);
      points.push_back({{x, y}, bar ? 1.0 : 0.0});
    }
  }
  return points;
}

double Bilinear(const cv::Mat& image, const Eigen::Vector2d& p, bool* inside) {
  const double x = p.x(), y = p.y();
  if (!(x >= 0.0 && y >= 0.0 && x < image.cols - 1 && y < image.rows - 1)) {
    *inside = false;
    return 0.0;
  }
  const int u = static_cast<int>(x), v = static_cast<int>(y);
  const double fx = x - u, fy = y - v;
  const std::uint8_t* r0 = image.ptr<std::uint8_t>(v);
  const std::uint8_t* r1 = image.ptr<std::uint8_t>(v + 1);
  return (1 - fy) * ((1 - fx) * r0[u] + fx * r0[u + 1]) + fy * ((1 - fx) * r1[u] + fx * r1[u + 1]);
}

// Normalized correlation of the template values with the image under them.
template <typename ToPixel>
double Score(const cv::Mat& image, const std::vector<TemplatePoint>& t, const Pose2& pose, ToPixel to_pixel) {
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  double st = 0, si = 0, stt = 0, sii = 0, sti = 0;
  bool inside = true;
  for (const TemplatePoint& p : t) {
    const Eigen::Vector2d yard(pose.x_m + c * p.q_rover.x() - s * p.q_rover.y(),
                               pose.y_m + s * p.q_rover.x() + c * p.q_rover.y());
    const double i = Bilinear(image, to_pixel(yard), &inside);
    st += p.value;
    si += i;
    stt += p.value * p.value;
    sii += i * i;
    sti += p.value * i;
  }
  if (!inside) return -1.0;
  const double n = static_cast<double>(t.size());
  const double cov = sti - st * si / n, vt = stt - st * st / n, vi = sii - si * si / n;
  return vt > 0 && vi > 1e-9 ? cov / std::sqrt(vt * vi) : -1.0;
}

}  // namespace

proto::CrossLocatorOptions DefaultCrossLocatorOptions() {
  proto::CrossLocatorOptions o;
  o.set_cross_height_m(0.30);
  o.set_search_radius_m(0.5);
  o.set_search_yaw_deg(45.0);
  o.set_min_score(0.5);
  o.set_body_length_m(0.60);
  o.set_body_width_m(0.30);
  o.set_cross_bar_length_m(0.24);
  o.set_cross_bar_width_m(0.04);
  return o;
}

Status ValidateCrossLocatorOptions(const proto::CrossLocatorOptions& o) {
  if (!(o.cross_height_m() >= 0.0)) return Status::Error("cross_height_m must be >= 0");
  if (!(o.search_radius_m() > 0.0 && o.search_radius_m() <= 3.0)) return Status::Error("search_radius_m must be in (0, 3]");
  if (!(o.search_yaw_deg() >= 0.0 && o.search_yaw_deg() <= 90.0)) return Status::Error("search_yaw_deg must be in [0, 90]");
  if (!(o.body_length_m() > 0.1 && o.body_width_m() > 0.1 && o.cross_bar_length_m() > 0.0 && o.cross_bar_width_m() > 0.0)) {
    return Status::Error("the body and cross dimensions must be positive (body at least 0.1 m)");
  }
  return Status::Ok();
}

StatusOr<RoverFix> LocateRover(const cv::Mat& gray, const proto::SkyCameraCalibration& calibration,
                               const Pose2& seed, const proto::CrossLocatorOptions& o) {
  if (Status s = ValidateCrossLocatorOptions(o); !s.ok()) return s;
  if (gray.type() != CV_8UC1) return Status::Error("the sky image must be 8-bit grayscale");
  if (gray.cols != static_cast<int>(calibration.image_width()) || gray.rows != static_cast<int>(calibration.image_height())) {
    return Status::Error("the sky image is " + std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
                         " but the calibration is for " + std::to_string(calibration.image_width()) + "x" +
                         std::to_string(calibration.image_height()));
  }
  const double h = o.cross_height_m();
  // Coarse search through the mapping's tangent at the seed (a few pixels off at the search's
  // edge, which the exact refinement removes): the fine polynomial per sample would cost 20x.
  const Eigen::Vector2d seed_xy(seed.x_m, seed.y_m);
  const Eigen::Vector2d seed_px = PixelFromYard(calibration, seed_xy, h);
  Eigen::Matrix2d jacobian;
  constexpr double kD = 0.01;
  jacobian.col(0) = (PixelFromYard(calibration, seed_xy + Eigen::Vector2d(kD, 0), h) -
                     PixelFromYard(calibration, seed_xy - Eigen::Vector2d(kD, 0), h)) / (2 * kD);
  jacobian.col(1) = (PixelFromYard(calibration, seed_xy + Eigen::Vector2d(0, kD), h) -
                     PixelFromYard(calibration, seed_xy - Eigen::Vector2d(0, kD), h)) / (2 * kD);
  auto tangent = [&](const Eigen::Vector2d& xy) { return Eigen::Vector2d(seed_px + jacobian * (xy - seed_xy)); };
  auto exact = [&](const Eigen::Vector2d& xy) { return PixelFromYard(calibration, xy, h); };

  const std::vector<TemplatePoint> coarse = MakeTemplate(o, 0.02), fine = MakeTemplate(o, 0.01);
  Pose2 best = seed;
  double best_score = -2.0;
  const double step_m = 0.02, step_rad = 7.5 * kPi / 180.0;
  const double radius = o.search_radius_m(), yaw_span = o.search_yaw_deg() * kPi / 180.0;
  for (double dy = -radius; dy <= radius + 1e-9; dy += step_m) {
    for (double dx = -radius; dx <= radius + 1e-9; dx += step_m) {
      if (dx * dx + dy * dy > radius * radius) continue;
      for (double dyaw = -yaw_span; dyaw <= yaw_span + 1e-9; dyaw += step_rad) {
        const Pose2 candidate{seed.x_m + dx, seed.y_m + dy, seed.yaw_rad + dyaw};
        const double score = Score(gray, coarse, candidate, tangent);
        if (score > best_score) {
          best_score = score;
          best = candidate;
        }
      }
    }
  }
  // Refinement: coordinate descent through the exact mapping with halving steps.
  best_score = Score(gray, fine, best, exact);
  double step_xy = 0.01, step_yaw = 2.0 * kPi / 180.0;
  for (int round = 0; round < 6; ++round, step_xy *= 0.5, step_yaw *= 0.5) {
    for (bool improved = true; improved;) {
      improved = false;
      for (int axis = 0; axis < 3; ++axis) {
        for (double sign : {-1.0, 1.0}) {
          Pose2 candidate = best;
          if (axis == 0) candidate.x_m += sign * step_xy;
          if (axis == 1) candidate.y_m += sign * step_xy;
          if (axis == 2) candidate.yaw_rad += sign * step_yaw;
          const double score = Score(gray, fine, candidate, exact);
          if (score > best_score + 1e-12) {
            best_score = score;
            best = candidate;
            improved = true;
          }
        }
      }
    }
  }
  if (best_score < o.min_score()) {
    return Status::Error("the rover's cross was not found within " + std::to_string(radius) +
                         " m of the seed (best correlation " + std::to_string(best_score) + ")");
  }
  best.yaw_rad = std::remainder(best.yaw_rad, 2 * kPi);
  return RoverFix{best, best_score, exact({best.x_m, best.y_m})};
}

cv::Mat DrawSkyOverlay(const cv::Mat& gray, const proto::SkyCameraCalibration& calibration,
                       const std::optional<Pose2>& estimate, const std::optional<Pose2>& truth, double height_m) {
  cv::Mat out;
  if (gray.channels() == 1) {
    cv::cvtColor(gray, out, cv::COLOR_GRAY2BGR);
  } else {
    out = gray.clone();
  }
  auto draw = [&](const Pose2& pose, const cv::Scalar& colour) {
    const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
    auto px = [&](double x, double y) {
      const Eigen::Vector2d p = PixelFromYard(calibration, {x, y}, height_m);
      return cv::Point2d(p.x(), p.y());
    };
    const cv::Point2d centre = px(pose.x_m, pose.y_m), nose = px(pose.x_m + 0.3 * c, pose.y_m + 0.3 * s);
    const cv::Point2d left = px(pose.x_m - 0.15 * s, pose.y_m + 0.15 * c);
    const cv::Point2d right = px(pose.x_m + 0.15 * s, pose.y_m - 0.15 * c);
    constexpr int kShift = 4;  // subpixel drawing
    auto fixed = [](const cv::Point2d& p) { return cv::Point(cvRound(p.x * 16), cvRound(p.y * 16)); };
    cv::line(out, fixed(centre), fixed(nose), colour, 1, cv::LINE_AA, kShift);
    cv::line(out, fixed(left), fixed(right), colour, 1, cv::LINE_AA, kShift);
    cv::circle(out, fixed(nose), 3 * 16, colour, 1, cv::LINE_AA, kShift);
  };
  if (truth) draw(*truth, cv::Scalar(255, 255, 255));
  if (estimate) draw(*estimate, cv::Scalar(255, 120, 40));
  cv::putText(out, "blue: estimate  white: ground truth", cv::Point(6, 16), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return out;
}

}  // namespace rover
