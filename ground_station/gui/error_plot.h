#pragma once

#include <optional>
#include <vector>

#include <QPointF>
#include <QWidget>

#include "common/geometry/pose2.h"

class QLabel;
class QStackedWidget;
namespace QtCharts {
class QChart;
class QLineSeries;
class QValueAxis;
}  // namespace QtCharts

namespace rover::gui {

// Position error against step, after the thesis's figs. 4.10-4.12: |EKF - truth| and
// |dead reckoning - truth| in metres, one point per new pose. Telemetry repeats the pose between
// motions and looks; a sample is taken only when the estimate or the dead-reckoned pose changed, so
// a step is an odometry increment or a registration (several, when they come faster than the
// telemetry). Until a pose with ground truth arrives it says there is none; telemetry that later
// lacks the truth (the sky camera lost the rover) adds no point and leaves the plot up.
class ErrorPlot : public QWidget {
  Q_OBJECT

 public:
  explicit ErrorPlot(QWidget* parent = nullptr);

  // Feeds one telemetry's poses; returns true when it made a new step.
  bool AddPoses(const Pose2& estimate, const std::optional<Pose2>& dead_reckoned, const std::optional<Pose2>& truth);
  void Clear();

  // The plotted points (x: step, y: error in m), for tests.
  std::vector<QPointF> ekf_points() const;
  std::vector<QPointF> dead_reckoned_points() const;
  bool showing_plot() const;

  QSize sizeHint() const override { return {420, 320}; }

 private:
  void Rescale();

  QStackedWidget* stack_;
  QLabel* no_truth_label_;
  QtCharts::QChart* chart_;
  QtCharts::QLineSeries* ekf_series_;
  QtCharts::QLineSeries* dead_reckoned_series_;
  QtCharts::QValueAxis* step_axis_;
  QtCharts::QValueAxis* error_axis_;
  std::optional<Pose2> last_estimate_;
  std::optional<Pose2> last_dead_reckoned_;
  int steps_ = 0;
  double max_error_m_ = 0.0;
};

}  // namespace rover::gui
