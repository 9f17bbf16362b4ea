#include "ground_station/gui/map_view.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <QMouseEvent>
#include <QPainter>
#include <QFontMetrics>
#include <QPainterPath>
#include <QPolygonF>
#include <QStringList>

namespace rover::gui {
namespace {
constexpr int kMarginPx = 24;
// Above the yard: a line with the estimate, a line with the legend.
constexpr int kTopMarginPx = 46;
constexpr double kEllipseSigmas = 2.0;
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

void MapView::SetYardOutline(const proto::YardOutline& yard) {
  if (!(yard.size_x_m() > 0 && yard.size_y_m() > 0 && std::isfinite(yard.size_x_m()) && std::isfinite(yard.size_y_m()))) return;
  outline_.clear();
  for (const auto& p : yard.outline()) {
    if (std::isfinite(p.x_m()) && std::isfinite(p.y_m())) outline_.emplace_back(p.x_m(), p.y_m());
  }
  SetYardSize(yard.size_x_m(), yard.size_y_m());
}

void MapView::SetNavigation(const proto::NavigationStatus& status, const NavField& field) {
  navigation_ = status;
  field_ = field;
  update();
}

void MapView::SetWorldMap(const proto::WorldMapData& map) {
  // Highest and lowest point per cell, then a rock where a cell stands above its neighbourhood's floor.
  std::map<std::pair<int, int>, std::pair<float, float>> cells;  // (ix, iy) -> (lowest, highest)
  const auto& xyz = map.points_xyz_m();
  for (int i = 0; i + 2 < xyz.size(); i += 3) {
    if (!std::isfinite(xyz[i]) || !std::isfinite(xyz[i + 1]) || !std::isfinite(xyz[i + 2])) continue;
    const std::pair<int, int> key(static_cast<int>(std::floor(xyz[i] / kRockCellM)), static_cast<int>(std::floor(xyz[i + 1] / kRockCellM)));
    auto [it, fresh] = cells.try_emplace(key, xyz[i + 2], xyz[i + 2]);
    if (!fresh) it->second = {std::min(it->second.first, xyz[i + 2]), std::max(it->second.second, xyz[i + 2])};
  }
  rocks_.clear();
  constexpr int kReach = 4;            // 20 cm round the cell
  constexpr float kHalfWheelM = 0.0325f;
  for (const auto& [key, range] : cells) {
    float floor = range.first;
    for (int dx = -kReach; dx <= kReach; ++dx) {
      for (int dy = -kReach; dy <= kReach; ++dy) {
        auto it = cells.find({key.first + dx, key.second + dy});
        if (it != cells.end()) floor = std::min(floor, it->second.first);
      }
    }
    if (range.second - floor > kHalfWheelM) rocks_.emplace_back((key.first + 0.5) * kRockCellM, (key.second + 0.5) * kRockCellM);
  }
  update();
}

void MapView::SetClickMode(ClickMode mode, double obstacle_radius_m) {
  click_mode_ = mode;
  obstacle_radius_m_ = obstacle_radius_m;
  setCursor(mode == ClickMode::kObstacle ? Qt::CrossCursor : Qt::ArrowCursor);
  setToolTip(mode == ClickMode::kObstacle ? "Click to designate an obstacle" : "Click to designate a goal");
}

QColor MapView::StreamlineColor() { return QColor(120, 200, 255); }
QColor MapView::ObstacleColor() { return QColor(200, 30, 30); }
QColor MapView::RockColor() { return QColor(70, 55, 45); }

void MapView::DrawNavigation(QPainter& painter) const {
  const double s = Scale();
  // The world map's rocks, cell by cell.
  painter.setPen(Qt::NoPen);
  painter.setBrush(RockColor());
  const double cell = std::max(2.0, kRockCellM * s);
  for (const QPointF& r : rocks_) {
    const QPointF c = ToWidget(r.x(), r.y());
    painter.drawRect(QRectF(c.x() - cell / 2, c.y() - cell / 2, cell, cell));
  }
  // The flow's bodies (grown) faint, the obstacles themselves solid.
  auto polyline = [&](const std::vector<QPointF>& line, bool closed) {
    QPainterPath path;
    if (line.empty()) return path;
    path.moveTo(ToWidget(line[0].x(), line[0].y()));
    for (std::size_t i = 1; i < line.size(); ++i) path.lineTo(ToWidget(line[i].x(), line[i].y()));
    if (closed) path.closeSubpath();
    return path;
  };
  painter.setBrush(Qt::NoBrush);
  painter.setPen(QPen(QColor(200, 30, 30, 110), 1, Qt::DashLine));
  for (const auto& b : field_.boundaries) painter.drawPath(polyline(b, true));
  painter.setPen(QPen(StreamlineColor(), 1.2));
  for (const auto& line : field_.streamlines) painter.drawPath(polyline(line, false));
  for (const proto::NavObstacle& o : navigation_.obstacles()) {
    const QPointF c = ToWidget(o.center().x_m(), o.center().y_m());
    const bool ellipse = o.semi_major_m() > 0 && o.semi_minor_m() > 0;
    const double a = (ellipse ? o.semi_major_m() : o.radius_m()) * s, b = (ellipse ? o.semi_minor_m() : o.radius_m()) * s;
    const bool mine = o.source() != proto::OBSTACLE_SOURCE_MAP;
    painter.save();
    painter.translate(c);
    painter.rotate(-RadToDeg(o.orientation_rad()));
    QColor fill = mine ? ObstacleColor() : RockColor();
    fill.setAlpha(70);
    painter.setBrush(fill);
    painter.setPen(QPen(mine ? ObstacleColor() : RockColor(), 2));
    painter.drawEllipse(QPointF(0, 0), a, b);
    painter.restore();
  }
  // The goal the rover is going to, and the way the planner wants to go now.
  if (navigation_.has_goal()) {
    const QPointF g = ToWidget(navigation_.goal().x_m(), navigation_.goal().y_m());
    painter.setPen(QPen(QColor(20, 160, 60), 2));
    painter.setBrush(Qt::NoBrush);
    painter.drawEllipse(g, navigation_.tolerance_m() * s, navigation_.tolerance_m() * s);
  }
  if (estimate_ && !navigation_.routine().empty() && std::isfinite(navigation_.planned_heading_rad())) {
    const QPointF from = ToWidget(estimate_->x_m, estimate_->y_m);
    const double h = navigation_.planned_heading_rad();
    const QPointF to = ToWidget(estimate_->x_m + 0.6 * std::cos(h), estimate_->y_m + 0.6 * std::sin(h));
    painter.setPen(QPen(QColor(230, 0, 200), 3));
    painter.drawLine(from, to);
    const double back = std::atan2(from.y() - to.y(), from.x() - to.x());
    for (double side : {-0.5, 0.5}) painter.drawLine(to, to + QPointF(10 * std::cos(back + side), 10 * std::sin(back + side)));
  }
}

void MapView::SetPose(const Pose2& estimate, const std::optional<Pose2>& truth) {
  SetPose(estimate, truth, std::nullopt, std::nullopt);
}

void MapView::SetPose(const Pose2& estimate, const std::optional<Pose2>& truth,
                      const std::optional<Pose2>& dead_reckoned, const std::optional<PositionCovariance>& covariance) {
  // A pose that is not finite would draw nowhere or everywhere: it keeps the last good one.
  if (estimate.IsFinite()) {
    estimate_ = estimate;
    Append(&track_, {estimate.x_m, estimate.y_m});
  }
  truth_ = truth && truth->IsFinite() ? truth : std::nullopt;
  if (truth_) Append(&truth_track_, {truth_->x_m, truth_->y_m});
  dead_reckoned_ = dead_reckoned && dead_reckoned->IsFinite() ? dead_reckoned : std::nullopt;
  if (dead_reckoned_) Append(&dead_reckoned_track_, {dead_reckoned_->x_m, dead_reckoned_->y_m});
  covariance_ = covariance;
  update();
}

std::optional<CovarianceEllipse> MapView::ellipse() const {
  if (!estimate_ || !covariance_) return std::nullopt;
  return EllipseOf(*covariance_, kEllipseSigmas);
}

void MapView::SetSamples(const std::vector<KnownSample>& samples, quint32 picked) {
  samples_ = samples;
  picked_sample_ = picked;
  update();
}

QColor MapView::SampleColor() { return QColor(255, 225, 0); }

void MapView::DrawSamples(QPainter& painter) const {
  const double s = Scale();
  // Samples a few centimetres apart share one label, or the labels would overprint.
  struct Label {
    QPointF at;
    QStringList ids;
  };
  std::vector<Label> labels;
  constexpr double kLabelMergePx = 16.0;
  for (const KnownSample& sample : samples_) {
    const auto& w = sample.record.found_world_m();
    const QPointF at = ToWidget(w.x(), w.y());
    // The stone's size when known, and never smaller than a few pixels.
    const double radius_px = std::max(4.0, 0.5 * std::max(sample.record.diameter_m(), 0.03) * s);
    if (sample.cached) {
      painter.setPen(QPen(QColor(90, 90, 90), 2));
      painter.setBrush(Qt::NoBrush);
    } else {
      painter.setPen(QPen(QColor(60, 50, 0), 1));
      painter.setBrush(SampleColor());
    }
    painter.drawEllipse(at, radius_px, radius_px);
    if (sample.id == picked_sample_) {
      painter.setPen(QPen(SampleColor(), 2));
      painter.setBrush(Qt::NoBrush);
      painter.drawEllipse(at, radius_px + 5, radius_px + 5);
    }
    const QString id = QString("s%1%2").arg(sample.id).arg(sample.cached ? " (cached)" : "");
    auto near = std::find_if(labels.begin(), labels.end(), [&](const Label& l) {
      return std::hypot(l.at.x() - at.x(), l.at.y() - at.y()) < kLabelMergePx;
    });
    if (near == labels.end()) {
      labels.push_back({at, {id}});
    } else {
      near->ids << id;
    }
  }
  painter.setPen(QColor(20, 20, 20));
  for (const Label& l : labels) painter.drawText(l.at + QPointF(8, -8), l.ids.join(", "));
}

QColor MapView::EstimateColor() { return QColor(30, 90, 200); }
QColor MapView::DeadReckonedColor() { return QColor(240, 130, 20); }
QColor MapView::TruthColor() { return QColor(255, 255, 255); }
QColor MapView::EllipseColor() { return QColor(40, 230, 230); }

double MapView::Scale() const {
  const double w = width() - 2.0 * kMarginPx, h = height() - kTopMarginPx - kMarginPx;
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
  // See-through, so the tracks and the truth under the body still show.
  QColor fill = color.lighter(150);
  fill.setAlpha(130);
  painter.setPen(QPen(color, 2));
  painter.setBrush(filled ? QBrush(fill) : Qt::NoBrush);
  painter.drawPath(body);
}

void MapView::paintEvent(QPaintEvent*) {
  QPainter painter(this);
  painter.setRenderHint(QPainter::Antialiasing);
  painter.fillRect(rect(), QColor(40, 36, 34));
  const QRectF yard(ToWidget(0, size_y_m_), ToWidget(size_x_m_, 0));
  if (outline_.size() >= 3) {
    QPolygonF polygon;
    for (const QPointF& p : outline_) polygon << ToWidget(p.x(), p.y());
    painter.setPen(QPen(QColor(230, 230, 230), 2));
    painter.setBrush(QColor(176, 140, 110));
    painter.drawPolygon(polygon);
  } else {
    painter.fillRect(yard, QColor(176, 140, 110));
  }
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
  QColor truth_line = TruthColor();
  truth_line.setAlpha(180);
  draw_track(truth_track_, truth_line);
  draw_track(dead_reckoned_track_, DeadReckonedColor());
  draw_track(track_, EstimateColor());
  DrawNavigation(painter);
  DrawSamples(painter);
  if (goal_m_) {
    const QPointF g = ToWidget(goal_m_->x(), goal_m_->y());
    painter.setPen(QPen(QColor(220, 30, 30), 3));
    painter.drawLine(g + QPointF(-8, -8), g + QPointF(8, 8));
    painter.drawLine(g + QPointF(-8, 8), g + QPointF(8, -8));
    painter.drawText(g + QPointF(10, -10), QString("goal (%1, %2)").arg(goal_m_->x(), 0, 'f', 2).arg(goal_m_->y(), 0, 'f', 2));
  }
  if (truth_) DrawRover(painter, *truth_, TruthColor(), false);
  if (dead_reckoned_) DrawRover(painter, *dead_reckoned_, DeadReckonedColor(), false);
  if (estimate_) DrawRover(painter, *estimate_, EstimateColor(), true);
  // Last, so the rover's body does not hide an ellipse smaller than itself.
  DrawEllipse(painter);
  DrawHeader(painter);
}

void MapView::DrawEllipse(QPainter& painter) const {
  const std::optional<CovarianceEllipse> e = ellipse();
  if (!e) return;
  const double s = Scale();
  painter.save();
  painter.translate(ToWidget(estimate_->x_m, estimate_->y_m));
  // The widget's y runs down: an angle counter-clockwise in the yard is clockwise on screen.
  painter.rotate(-RadToDeg(e->major_axis_rad));
  painter.setPen(QPen(EllipseColor(), 2));
  painter.setBrush(Qt::NoBrush);
  painter.drawEllipse(QPointF(0, 0), e->major_m * s, e->minor_m * s);
  painter.restore();
}

void MapView::DrawHeader(QPainter& painter) const {
  painter.setPen(Qt::white);
  QString line = "no pose yet";
  if (estimate_) {
    line = QString("estimate x %1 m  y %2 m  yaw %3 deg")
               .arg(estimate_->x_m, 0, 'f', 2)
               .arg(estimate_->y_m, 0, 'f', 2)
               .arg(RadToDeg(estimate_->yaw_rad), 0, 'f', 1);
    if (const std::optional<CovarianceEllipse> e = ellipse()) {
      line += QString("   2σ %1 × %2 m").arg(e->major_m, 0, 'f', 3).arg(e->minor_m, 0, 'f', 3);
    }
    if (dead_reckoned_) {
      line += QString("   DR %1 m away")
                  .arg(std::hypot(dead_reckoned_->x_m - estimate_->x_m, dead_reckoned_->y_m - estimate_->y_m), 0, 'f', 2);
    }
  }
  painter.drawText(QRectF(6, 4, width() - 12, 18), Qt::AlignLeft, line);

  // The legend: a swatch and a name per thing drawn.
  const QFontMetrics metrics = painter.fontMetrics();
  double x = 6;
  const double y = 24 + 9;
  auto item = [&](const QColor& color, const QString& name, bool ring) {
    painter.setPen(QPen(color, 2));
    painter.setBrush(Qt::NoBrush);
    if (ring) {
      painter.drawEllipse(QPointF(x + 9, y), 9, 5);
    } else {
      painter.drawLine(QPointF(x, y), QPointF(x + 18, y));
    }
    painter.setPen(Qt::white);
    painter.drawText(QPointF(x + 24, y + metrics.ascent() / 2.0 - 1), name);
    x += 24 + metrics.horizontalAdvance(name) + 16;
  };
  item(EstimateColor(), "EKF estimate", false);
  item(DeadReckonedColor(), "dead reckoning", false);
  if (!truth_track_.empty()) item(TruthColor(), "truth", false);
  item(EllipseColor(), "EKF 2σ", true);
  if (!samples_.empty()) item(SampleColor(), "samples", true);
  if (!field_.streamlines.empty()) item(StreamlineColor(), "streamlines", false);
  if (navigation_.obstacles_size() > 0) item(ObstacleColor(), "obstacles", true);
  if (!rocks_.empty()) item(RockColor(), "rocks (world map)", false);
}

void MapView::mousePressEvent(QMouseEvent* event) {
  if (event->button() != Qt::LeftButton) return;
  const QPointF p = ToYard(event->pos());
  if (click_mode_ == ClickMode::kObstacle) {
    if (p.x() >= 0 && p.y() >= 0 && p.x() <= size_x_m_ && p.y() <= size_y_m_) emit obstacleDesignated(p.x(), p.y(), obstacle_radius_m_);
    return;
  }
  SetGoal(p.x(), p.y());
}

void MapView::SetGoal(double x_m, double y_m) {
  if (!(x_m >= 0 && y_m >= 0 && x_m <= size_x_m_ && y_m <= size_y_m_)) return;  // off the yard (or NaN)
  goal_m_ = QPointF(x_m, y_m);
  update();
  emit goalDesignated(x_m, y_m);
}

}  // namespace rover::gui
