#include "rover_server/lab/roaming_acquisition_plot.h"

#include <optional>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rover_server/lab/roaming_acquisition_eval.h"
#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/sim_sky_camera.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

const cv::Scalar kTruth(255, 255, 255), kEstimate(60, 220, 60), kAcquired(0, 215, 255), kFailed(60, 60, 255);

void Legend(cv::Mat& image, int x, int y, const cv::Scalar& colour, const std::string& text, bool line) {
  if (line) {
    cv::line(image, {x, y - 4}, {x + 24, y - 4}, colour, 2, cv::LINE_AA);
  } else {
    cv::circle(image, {x + 12, y - 4}, 5, colour, cv::FILLED, cv::LINE_AA);
  }
  cv::putText(image, text, {x + 30, y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
}

}  // namespace

Status WriteAcquisitionPlot(const SimSkyCamera& sky, const SimWorld& world, const RoamingAcquisitionRun& run,
                            const std::string& title, const std::string& png_path) {
  cv::Mat grey = sky.Render(SceneOverlay{}, 1);
  cv::Mat image;
  cv::cvtColor(grey, image, cv::COLOR_GRAY2BGR);
  auto pixel = [&](double x, double y) -> std::optional<cv::Point> {
    auto p = sky.WorldToPixel({x, y, world.GroundHeight(x, y)});
    if (!p) return std::nullopt;
    return cv::Point(static_cast<int>(std::lround(p->x())), static_cast<int>(std::lround(p->y())));
  };
  auto draw = [&](const std::vector<Pose2>& track, const cv::Scalar& colour) {
    for (std::size_t i = 1; i < track.size(); ++i) {
      auto a = pixel(track[i - 1].x_m, track[i - 1].y_m), b = pixel(track[i].x_m, track[i].y_m);
      if (a && b) cv::line(image, *a, *b, colour, 2, cv::LINE_AA);
    }
  };
  draw(run.truth, kTruth);
  draw(run.estimate, kEstimate);
  if (!run.truth.empty()) {
    if (auto s = pixel(run.truth.front().x_m, run.truth.front().y_m)) {
      cv::drawMarker(image, *s, kTruth, cv::MARKER_SQUARE, 12, 2, cv::LINE_AA);
    }
  }
  for (const AcquisitionAttempt& a : run.attempt_log) {
    auto p = pixel(a.target_true_xy.x(), a.target_true_xy.y());
    if (!p) continue;
    if (a.success) {
      cv::circle(image, *p, 6, kAcquired, cv::FILLED, cv::LINE_AA);
      cv::circle(image, *p, 6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    } else {
      cv::drawMarker(image, *p, kFailed, cv::MARKER_TILTED_CROSS, 12, 2, cv::LINE_AA);
    }
  }
  cv::rectangle(image, {0, 0}, {image.cols, 22}, cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(image, title, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kTruth, 1, cv::LINE_AA);
  // Top left, under the title: the sample field's start is at the bottom left.
  Legend(image, 10, 42, kTruth, "true path (simulator), start square", true);
  Legend(image, 10, 60, kEstimate, "the rover's estimate", true);
  Legend(image, 10, 78, kAcquired, "sample acquired", false);
  Legend(image, 10, 96, kFailed, "attempt failed (cross)", false);
  if (!cv::imwrite(png_path, image)) return Status::Error("cannot write " + png_path);
  return Status::Ok();
}

}  // namespace rover
