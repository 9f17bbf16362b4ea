#include "rover_server/lab/localization_plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/sim_sky_camera.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

const cv::Scalar kTruth(255, 255, 255), kEkf(60, 220, 60), kDeadReckoning(60, 60, 255);

void Legend(cv::Mat& image, int x, int y, const cv::Scalar& colour, const std::string& text) {
  cv::line(image, {x, y - 4}, {x + 24, y - 4}, colour, 2, cv::LINE_AA);
  cv::putText(image, text, {x + 30, y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
}

}  // namespace

Status WriteTumTrajectory(const std::string& path, const std::vector<double>& stamps_s, const std::vector<Pose2>& poses) {
  std::ofstream out(path);
  if (!out) return Status::Error("cannot write " + path);
  out << "# timestamp tx ty tz qx qy qz qw\n";
  for (std::size_t i = 0; i < poses.size() && i < stamps_s.size(); ++i) {
    char line[200];
    std::snprintf(line, sizeof(line), "%.3f %.5f %.5f 0 0 0 %.6f %.6f\n", stamps_s[i], poses[i].x_m, poses[i].y_m,
                  std::sin(0.5 * poses[i].yaw_rad), std::cos(0.5 * poses[i].yaw_rad));
    out << line;
  }
  return out ? Status::Ok() : Status::Error("cannot write " + path);
}

Status WriteTrackOverSky(const SimSkyCamera& sky, const SimWorld& world, const LocalizationPlot& plot,
                         const std::string& png_path) {
  SceneOverlay overlay;
  if (plot.goal_xy) overlay.goals_xy_m.push_back(*plot.goal_xy);
  cv::Mat grey = sky.Render(overlay, 1);
  cv::Mat image;
  cv::cvtColor(grey, image, cv::COLOR_GRAY2BGR);
  auto pixel = [&](double x, double y) -> std::optional<cv::Point2f> {
    auto p = sky.WorldToPixel({x, y, world.GroundHeight(x, y)});
    if (!p) return std::nullopt;
    return cv::Point2f(static_cast<float>(p->x()), static_cast<float>(p->y()));
  };
  auto draw = [&](const std::vector<Pose2>& track, const cv::Scalar& colour) {
    for (std::size_t i = 1; i < track.size(); ++i) {
      auto a = pixel(track[i - 1].x_m, track[i - 1].y_m), b = pixel(track[i].x_m, track[i].y_m);
      if (a && b) cv::line(image, *a, *b, colour, 2, cv::LINE_AA);
    }
  };
  draw(plot.dead_reckoned, kDeadReckoning);
  draw(plot.truth, kTruth);
  draw(plot.ekf, kEkf);
  // 2-sigma ellipses of the EKF's position, traced through the sky camera's lens.
  for (std::size_t i = 5; i < plot.ekf.size() && i < plot.covariances.size(); i += 10) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(plot.covariances[i].topLeftCorner<2, 2>());
    std::vector<cv::Point> outline;
    for (int k = 0; k <= 36; ++k) {
      const double a = 2.0 * 3.14159265358979 * k / 36.0;
      const Eigen::Vector2d d = eigen.eigenvectors() * Eigen::Vector2d(2.0 * std::sqrt(std::max(0.0, eigen.eigenvalues()(0))) * std::cos(a),
                                                                         2.0 * std::sqrt(std::max(0.0, eigen.eigenvalues()(1))) * std::sin(a));
      if (auto p = pixel(plot.ekf[i].x_m + d.x(), plot.ekf[i].y_m + d.y())) outline.emplace_back(*p);
    }
    if (outline.size() > 2) cv::polylines(image, outline, true, kEkf, 1, cv::LINE_AA);
  }
  cv::rectangle(image, {0, 0}, {image.cols, 22}, cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(image, plot.title, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kTruth, 1, cv::LINE_AA);
  Legend(image, 10, image.rows - 50, kTruth, "truth (simulator)");
  Legend(image, 10, image.rows - 32, kEkf, "EKF (registration + dead reckoning), 2-sigma");
  Legend(image, 10, image.rows - 14, kDeadReckoning, "dead reckoning");
  if (!cv::imwrite(png_path, image)) return Status::Error("cannot write " + png_path);
  return Status::Ok();
}

Status WriteErrorPlot(const std::string& title, const std::vector<double>& ekf_error_m,
                      const std::vector<double>& dr_error_m, const std::string& png_path) {
  const int width = 640, height = 360, left = 60, right = 20, top = 30, bottom = 40;
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const std::size_t n = std::max(ekf_error_m.size(), dr_error_m.size());
  double top_m = 0.1;
  for (double e : ekf_error_m) top_m = std::max(top_m, e);
  for (double e : dr_error_m) top_m = std::max(top_m, e);
  top_m = std::ceil(top_m * 5.0) / 5.0;
  auto at = [&](std::size_t i, double e) {
    const double x = left + (width - left - right) * (n > 1 ? static_cast<double>(i) / (n - 1) : 0.0);
    const double y = height - bottom - (height - top - bottom) * e / top_m;
    return cv::Point2d(x, y);
  };
  const cv::Scalar axis(0, 0, 0), grid(220, 220, 220);
  for (int k = 0; k <= 5; ++k) {
    const double e = top_m * k / 5.0;
    cv::line(image, at(0, e), at(n ? n - 1 : 0, e), grid, 1);
    char label[32];
    std::snprintf(label, sizeof(label), "%.2f", e);
    cv::putText(image, label, at(0, e) + cv::Point2d(-50, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1, cv::LINE_AA);
  }
  cv::line(image, at(0, 0), at(n ? n - 1 : 0, 0), axis, 1);
  cv::line(image, at(0, 0), at(0, top_m), axis, 1);
  auto draw = [&](const std::vector<double>& e, const cv::Scalar& colour) {
    for (std::size_t i = 1; i < e.size(); ++i) cv::line(image, at(i - 1, e[i - 1]), at(i, e[i]), colour, 2, cv::LINE_AA);
  };
  draw(dr_error_m, cv::Scalar(40, 40, 220));
  draw(ekf_error_m, cv::Scalar(40, 160, 40));
  cv::putText(image, title + ": position error (m) against iteration", {left, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, axis, 1,
              cv::LINE_AA);
  char count[32];
  std::snprintf(count, sizeof(count), "%zu", n);
  cv::putText(image, count, at(n ? n - 1 : 0, 0) + cv::Point2d(-10, 18), cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1, cv::LINE_AA);
  cv::putText(image, "dead reckoning", {width - 200, top + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(40, 40, 220), 1,
              cv::LINE_AA);
  cv::putText(image, "EKF", {width - 200, top + 34}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(40, 160, 40), 1, cv::LINE_AA);
  if (!cv::imwrite(png_path, image)) return Status::Error("cannot write " + png_path);
  return Status::Ok();
}

}  // namespace rover
