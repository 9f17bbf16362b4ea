#include "ground_station/gui/sky_view.h"

#include <cmath>

#include <QMouseEvent>
#include <QPainter>

#include "ground_station/gui/image_convert.h"

namespace rover::gui {

double EvaluateCubic(const google::protobuf::RepeatedField<double>& c, double a, double b) {
  if (c.size() < 10) return std::nan("");
  return c[0] + c[1] * a + c[2] * b + c[3] * a * a + c[4] * a * b + c[5] * b * b + c[6] * a * a * a +
         c[7] * a * a * b + c[8] * a * b * b + c[9] * b * b * b;
}

SkyView::SkyView(QWidget* parent) : QWidget(parent) {
  setMinimumSize(200, 160);
  setToolTip("Sky camera: click to designate a goal");
}

void SkyView::SetSky(const proto::SkyImage& sky) {
  sky_ = sky;
  image_ = ToQImage(sky.image());
  update();
}

void SkyView::SetPose(const Pose2& estimate, const std::optional<Pose2>& truth) {
  estimate_ = estimate;
  truth_ = truth;
  update();
}

QRectF SkyView::ImageRect() const {
  if (image_.isNull()) return {};
  const double scale = std::min(width() / static_cast<double>(image_.width()), height() / static_cast<double>(image_.height()));
  const double w = image_.width() * scale, h = image_.height() * scale;
  return QRectF((width() - w) / 2, (height() - h) / 2, w, h);
}

std::optional<QPointF> SkyView::ImageFromYard(double x, double y) const {
  const double u = EvaluateCubic(sky_.column_from_yard(), x, y), v = EvaluateCubic(sky_.row_from_yard(), x, y);
  if (!std::isfinite(u) || !std::isfinite(v)) return std::nullopt;
  return QPointF(u, v);
}

std::optional<QPointF> SkyView::YardFromImage(const QPointF& pixel) const {
  const double x = EvaluateCubic(sky_.x_from_pixel(), pixel.x(), pixel.y());
  const double y = EvaluateCubic(sky_.y_from_pixel(), pixel.x(), pixel.y());
  if (!std::isfinite(x) || !std::isfinite(y)) return std::nullopt;
  return QPointF(x, y);
}

void SkyView::paintEvent(QPaintEvent*) {
  QPainter painter(this);
  painter.fillRect(rect(), QColor(30, 30, 30));
  if (image_.isNull()) {
    painter.setPen(QColor(150, 150, 150));
    painter.drawText(rect(), Qt::AlignCenter, "no sky-camera image yet");
    return;
  }
  const QRectF target = ImageRect();
  painter.setRenderHint(QPainter::SmoothPixmapTransform);
  painter.drawImage(target, image_);
  const double scale = target.width() / image_.width();
  auto to_widget = [&](const QPointF& pixel) { return target.topLeft() + pixel * scale; };
  // A cross along the rover's body axes, 0.3 m arms, with a tick on the nose.
  auto draw_pose = [&](const Pose2& pose, const QColor& color) {
    const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
    const auto centre = ImageFromYard(pose.x_m, pose.y_m);
    const auto nose = ImageFromYard(pose.x_m + 0.3 * c, pose.y_m + 0.3 * s);
    const auto left = ImageFromYard(pose.x_m - 0.15 * s, pose.y_m + 0.15 * c);
    const auto right = ImageFromYard(pose.x_m + 0.15 * s, pose.y_m - 0.15 * c);
    if (!centre || !nose || !left || !right) return;
    painter.setPen(QPen(color, 2));
    painter.drawLine(to_widget(*centre), to_widget(*nose));
    painter.drawLine(to_widget(*left), to_widget(*right));
    painter.drawEllipse(to_widget(*nose), 3, 3);
  };
  if (truth_) draw_pose(*truth_, QColor(255, 255, 255));
  if (estimate_) draw_pose(*estimate_, QColor(40, 120, 255));
  painter.setPen(Qt::white);
  painter.drawText(QRectF(6, 4, width() - 12, 18), Qt::AlignLeft, "sky camera   blue: estimate   white: ground truth");
}

void SkyView::mousePressEvent(QMouseEvent* event) {
  if (event->button() != Qt::LeftButton || image_.isNull()) return;
  const QRectF target = ImageRect();
  if (!target.contains(event->pos())) return;
  const QPointF pixel = (event->pos() - target.topLeft()) / (target.width() / image_.width());
  if (const auto yard = YardFromImage(pixel)) emit goalDesignated(yard->x(), yard->y());
}

}  // namespace rover::gui
