#include "ground_station/gui/error_plot.h"

#include <algorithm>
#include <cmath>

#include <QLabel>
#include <QStackedWidget>
#include <QVBoxLayout>
#include <QtCharts/QChart>
#include <QtCharts/QChartView>
#include <QtCharts/QLegend>
#include <QtCharts/QLineSeries>
#include <QtCharts/QValueAxis>

#include "ground_station/gui/map_view.h"

namespace rover::gui {
namespace {

using QtCharts::QChart;
using QtCharts::QChartView;
using QtCharts::QLineSeries;
using QtCharts::QValueAxis;

// Poses closer than this are the same pose repeated by telemetry, not a new step.
constexpr double kSamePoseM = 1e-6;
constexpr double kSamePoseRad = 1e-6;

bool Moved(const std::optional<Pose2>& before, const std::optional<Pose2>& now) {
  if (before.has_value() != now.has_value()) return true;
  if (!now) return false;
  return std::abs(before->x_m - now->x_m) > kSamePoseM || std::abs(before->y_m - now->y_m) > kSamePoseM ||
         std::abs(WrapAngleRad(before->yaw_rad - now->yaw_rad)) > kSamePoseRad;
}

double Distance(const Pose2& a, const Pose2& b) { return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m); }

std::vector<QPointF> PointsOf(const QLineSeries* series) {
  const QVector<QPointF> points = series->pointsVector();
  return {points.begin(), points.end()};
}

}  // namespace

ErrorPlot::ErrorPlot(QWidget* parent) : QWidget(parent) {
  chart_ = new QChart;
  chart_->setTitle("Position error against step");
  chart_->setMargins(QMargins(4, 4, 4, 4));
  ekf_series_ = new QLineSeries;
  ekf_series_->setName("|EKF - truth|");
  ekf_series_->setPen(QPen(MapView::EstimateColor(), 2));
  dead_reckoned_series_ = new QLineSeries;
  dead_reckoned_series_->setName("|dead reckoning - truth|");
  dead_reckoned_series_->setPen(QPen(MapView::DeadReckonedColor(), 2));
  chart_->addSeries(dead_reckoned_series_);
  chart_->addSeries(ekf_series_);
  step_axis_ = new QValueAxis;
  step_axis_->setTitleText("step");
  step_axis_->setLabelFormat("%d");
  error_axis_ = new QValueAxis;
  error_axis_->setTitleText("error (m)");
  error_axis_->setLabelFormat("%.2f");
  chart_->addAxis(step_axis_, Qt::AlignBottom);
  chart_->addAxis(error_axis_, Qt::AlignLeft);
  for (QLineSeries* series : {ekf_series_, dead_reckoned_series_}) {
    series->attachAxis(step_axis_);
    series->attachAxis(error_axis_);
  }
  chart_->legend()->setAlignment(Qt::AlignTop);
  auto* view = new QChartView(chart_);
  view->setRenderHint(QPainter::Antialiasing);

  no_truth_label_ = new QLabel("No ground truth in the telemetry: the error needs the simulator's "
                               "(or the sky camera's) true pose.");
  no_truth_label_->setAlignment(Qt::AlignCenter);
  no_truth_label_->setWordWrap(true);
  stack_ = new QStackedWidget;
  stack_->addWidget(no_truth_label_);
  stack_->addWidget(view);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->addWidget(stack_);
  Rescale();
}

bool ErrorPlot::AddPoses(const Pose2& estimate, const std::optional<Pose2>& dead_reckoned,
                         const std::optional<Pose2>& truth) {
  if (!truth) {
    if (steps_ == 0) stack_->setCurrentWidget(no_truth_label_);
    return false;
  }
  stack_->setCurrentIndex(1);
  if (steps_ > 0 && !Moved(last_estimate_, estimate) && !Moved(last_dead_reckoned_, dead_reckoned)) return false;
  last_estimate_ = estimate;
  last_dead_reckoned_ = dead_reckoned;
  ++steps_;
  const double ekf_error_m = Distance(estimate, *truth);
  ekf_series_->append(steps_, ekf_error_m);
  max_error_m_ = std::max(max_error_m_, ekf_error_m);
  QString title = QString("Position error against step: now EKF %1 m").arg(ekf_error_m, 0, 'f', 3);
  if (dead_reckoned) {
    const double dead_reckoned_error_m = Distance(*dead_reckoned, *truth);
    dead_reckoned_series_->append(steps_, dead_reckoned_error_m);
    max_error_m_ = std::max(max_error_m_, dead_reckoned_error_m);
    title += QString(", dead reckoning %1 m").arg(dead_reckoned_error_m, 0, 'f', 3);
  }
  chart_->setTitle(title);
  Rescale();
  return true;
}

void ErrorPlot::Clear() {
  ekf_series_->clear();
  dead_reckoned_series_->clear();
  last_estimate_.reset();
  last_dead_reckoned_.reset();
  steps_ = 0;
  max_error_m_ = 0.0;
  chart_->setTitle("Position error against step");
  Rescale();
}

void ErrorPlot::Rescale() {
  // Whole steps on x; y from zero with a little headroom, never a degenerate range.
  step_axis_->setRange(0, std::max(10, steps_));
  step_axis_->applyNiceNumbers();
  error_axis_->setRange(0.0, std::max(0.05, 1.05 * max_error_m_));
  error_axis_->applyNiceNumbers();
}

std::vector<QPointF> ErrorPlot::ekf_points() const { return PointsOf(ekf_series_); }
std::vector<QPointF> ErrorPlot::dead_reckoned_points() const { return PointsOf(dead_reckoned_series_); }
bool ErrorPlot::showing_plot() const { return stack_->currentIndex() == 1; }

}  // namespace rover::gui
