#include "ground_station/gui/map_view.h"

#include <algorithm>
#include <cmath>

#include <QMouseEvent>
#include <QPainter>
#include <QPainterPath>

namespace rover::gui {
namespace {
constexpr int kMarginPx = 24;
constexpr std::size_t kMaxTrackPoints = 20000;
constexpr double kMinTrackStepM = 0.01;

void Append(std::vector<QPointF>* track, const QPointF& p) {
  if (!track->empty() && std::hypot(track->back().x() - p.x(), track->back().y() - p.y()) < kMinTrackStepM) return;
  if (track->size() >= kMaxTrackPoints) track->erase(track->begin(), track->begin() + kMaxTrackPoints / 10);
  track->push_back(p);
}
}  // namespace

MapView::MapView(QWidget* parent) : QWidget(parent) {
  setMinimumSize(240, 240);
  setMouseTracking(false);
  setToolTip("Click to designate a goal");
}

void MapView::SetYardSize(double size_x_m, double size_y_m) {
  size_x_m_ = size_x_m;
  size_y_m_ = size_y_m;
  update();
}

void MapView::SetPose(const Pose2& estimate, const std::optional<Pose2>& truth) {
  estimate_ = estimate;
  truth_ = truth;
  Append(&track_, {estimate.x_m, estimate.y_m});
  if (truth) Append(&truth_track_, {truth->x_m, truth->y_m});
  update();
}

double MapView::Scale() const {
  const double w = width() - 2.0 * kMarginPx, h = height() - 2.0 * kMarginPx;
  return std::max(1e-6, std::min(w / size_x_m_, h / size_y_m_));
}

QPointF MapView::ToWidget(double x_m, double y_m) const {
  const double s = Scale();
  // North up: yard y grows towards the top of the widget.
  return {kMarginPx + x_m * s, height() - kMarginPx - y_m * s};
}

QPointF MapView::ToYard(const QPointF& p) const {
  const double s = Scale();
  return {(p.x() - kMarginPx) / s, (height() - kMarginPx - p.y()) / s};
}

void MapView::DrawRover(QPainter& painter, const Pose2& pose, const QColor& color, bool filled) const {
  // LSR's footprint, about 0.6 x 0.45 m, with a nose showing the heading.
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  auto corner = [&](double fx, double fy) {
    return ToWidget(pose.x_m + c * fx - s * fy, pose.y_m + s * fx + c * fy);
  };
  QPainterPath body;
  body.moveTo(corner(0.38, 0.0));
  body.lineTo(corner(0.28, 0.22));
  body.lineTo(corner(-0.30, 0.22));
  body.lineTo(corner(-0.30, -0.22));
  body.lineTo(corner(0.28, -0.22));
  body.closeSubpath();
  painter.setPen(QPen(color, 2));
  painter.setBrush(filled ? QBrush(color.lighter(150)) : Qt::NoBrush);
  painter.drawPath(body);
}

void MapView::paintEvent(QPaintEvent*) {
  QPainter painter(this);
  painter.setRenderHint(QPainter::Antialiasing);
  painter.fillRect(rect(), QColor(40, 36, 34));
  const QRectF yard(ToWidget(0, size_y_m_), ToWidget(size_x_m_, 0));
  painter.fillRect(yard, QColor(176, 140, 110));
  // A 1 m grid, labelled along the edges.
  painter.setPen(QPen(QColor(150, 118, 92), 1));
  for (int i = 0; i <= static_cast<int>(size_x_m_); ++i) {
    painter.drawLine(ToWidget(i, 0), ToWidget(i, size_y_m_));
    painter.drawText(ToWidget(i, 0) + QPointF(-3, 14), QString::number(i));
  }
  for (int j = 0; j <= static_cast<int>(size_y_m_); ++j) {
    painter.drawLine(ToWidget(0, j), ToWidget(size_x_m_, j));
    painter.drawText(ToWidget(0, j) + QPointF(-16, 4), QString::number(j));
  }
  auto draw_track = [&](const std::vector<QPointF>& track, const QColor& color) {
    if (track.size() < 2) return;
    QPainterPath path;
    path.moveTo(ToWidget(track[0].x(), track[0].y()));
    for (std::size_t i = 1; i < track.size(); ++i) path.lineTo(ToWidget(track[i].x(), track[i].y()));
    painter.setPen(QPen(color, 2));
    painter.setBrush(Qt::NoBrush);
    painter.drawPath(path);
  };
  draw_track(truth_track_, QColor(255, 255, 255, 180));
  draw_track(track_, QColor(30, 90, 200));
  if (goal_m_) {
    const QPointF g = ToWidget(goal_m_->x(), goal_m_->y());
    painter.setPen(QPen(QColor(220, 30, 30), 3));
    painter.drawLine(g + QPointF(-8, -8), g + QPointF(8, 8));
    painter.drawLine(g + QPointF(-8, 8), g + QPointF(8, -8));
    painter.drawText(g + QPointF(10, -10), QString("goal (%1, %2)").arg(goal_m_->x(), 0, 'f', 2).arg(goal_m_->y(), 0, 'f', 2));
  }
  if (truth_) DrawRover(painter, *truth_, QColor(255, 255, 255), false);
  if (estimate_) DrawRover(painter, *estimate_, QColor(30, 90, 200), true);
  painter.setPen(Qt::white);
  painter.drawText(QRectF(6, 4, width() - 12, 18), Qt::AlignLeft,
                   estimate_ ? QString("estimate x %1 m  y %2 m  yaw %3 deg")
                                   .arg(estimate_->x_m, 0, 'f', 2)
                                   .arg(estimate_->y_m, 0, 'f', 2)
                                   .arg(RadToDeg(estimate_->yaw_rad), 0, 'f', 1)
                             : QString("no pose yet"));
  painter.drawText(QRectF(6, 4, width() - 12, 18), Qt::AlignRight, "blue: estimate   white: truth");
}

void MapView::mousePressEvent(QMouseEvent* event) {
  if (event->button() != Qt::LeftButton) return;
  const QPointF p = ToYard(event->pos());
  SetGoal(p.x(), p.y());
}

void MapView::SetGoal(double x_m, double y_m) {
  if (!(x_m >= 0 && y_m >= 0 && x_m <= size_x_m_ && y_m <= size_y_m_)) return;  // off the yard (or NaN)
  goal_m_ = QPointF(x_m, y_m);
  update();
  emit goalDesignated(x_m, y_m);
}

}  // namespace rover::gui
