#include "ground_station/gui/stereo_view.h"

#include <algorithm>

#include <QCheckBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QMouseEvent>
#include <QPainter>
#include <QPixmap>
#include <QVBoxLayout>

#include "ground_station/gui/image_convert.h"

namespace rover::gui {
namespace {
QColor LevelColor(unsigned step_px) {
  switch (step_px) {
    case 16: return QColor(255, 60, 60);
    case 8: return QColor(255, 170, 0);
    case 4: return QColor(60, 220, 60);
    case 2: return QColor(0, 200, 255);
    default: return QColor(200, 120, 255);
  }
}
}  // namespace

StereoView::StereoView(QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  auto* images = new QHBoxLayout;
  for (QLabel** label : {&left_, &right_}) {
    *label = new QLabel("no stereo images yet");
    (*label)->setAlignment(Qt::AlignCenter);
    (*label)->setMinimumSize(160, 120);
    (*label)->setStyleSheet("QLabel { background: #202020; color: #909090; }");
    images->addWidget(*label, 1);
  }
  left_->setToolTip("left navigation camera: click on a sample to designate it");
  left_->installEventFilter(this);
  left_->setCursor(Qt::CrossCursor);
  right_->setToolTip("right navigation camera");
  layout->addLayout(images, 1);
  auto* bar = new QHBoxLayout;
  overlay_ = new QCheckBox("overlay terrain map (grey: interesting, colour: matched at level 16 / 8 / 4 / 2 / 1)");
  overlay_->setChecked(true);
  caption_ = new QLabel;
  bar->addWidget(overlay_);
  bar->addStretch(1);
  bar->addWidget(caption_);
  layout->addLayout(bar);
  connect(overlay_, &QCheckBox::toggled, this, [this] { Rescale(); });
}

void StereoView::SetImages(const QImage& left, const QImage& right) {
  left_image_ = left;
  right_image_ = right;
  has_images_ = !left.isNull() && !right.isNull();
  Rescale();
}

void StereoView::SetPair(const proto::StereoPair& pair) {
  frame_id_ = pair.frame_id();
  caption_->setText(QString("frame %1, rover time %2 s").arg(pair.frame_id()).arg(pair.rover_time_s(), 0, 'f', 1));
  SetImages(ToQImage(pair.left()), ToQImage(pair.right()));
}

void StereoView::SetTerrainMap(const proto::TerrainMapData& map) {
  map_ = map;
  Rescale();
}

QImage StereoView::Overlaid(const QImage& base, bool left) const {
  if (!overlay_->isChecked() || map_.frame_id() != frame_id_) return base;
  QImage out = base.convertToFormat(QImage::Format_RGB32);
  QPainter painter(&out);
  if (left) {
    painter.setPen(QPen(QColor(160, 160, 160), 1));
    for (int i = 0; i + 1 < map_.interest_uv_size(); i += 2) painter.drawPoint(map_.interest_uv(i), map_.interest_uv(i + 1));
  }
  const auto& uv = left ? map_.pixels_uv() : map_.matches_uv();
  for (int i = 0; i + 1 < uv.size(); i += 2) {
    const unsigned step = i / 2 < map_.step_px_size() ? map_.step_px(i / 2) : 1;
    painter.setPen(QPen(LevelColor(step), 1));
    painter.drawPoint(QPointF(uv[i], uv[i + 1]));
  }
  return out;
}

void StereoView::resizeEvent(QResizeEvent* event) {
  QWidget::resizeEvent(event);
  Rescale();
}

QWidget* StereoView::left_label() const { return left_; }

namespace {
// The pixmap is the image scaled to fit the label, aspect kept, centred.
struct Fit {
  double scale = 0.0, x0 = 0.0, y0 = 0.0;
};
Fit FitOf(const QSize& image, const QSize& label) {
  Fit f;
  if (image.isEmpty() || label.isEmpty()) return f;
  f.scale = std::min(static_cast<double>(label.width()) / image.width(), static_cast<double>(label.height()) / image.height());
  f.x0 = 0.5 * (label.width() - f.scale * image.width());
  f.y0 = 0.5 * (label.height() - f.scale * image.height());
  return f;
}
}  // namespace

std::optional<QPointF> StereoView::LeftImageToLabel(double u, double v) const {
  const Fit f = FitOf(left_image_.size(), left_->size());
  if (!has_images_ || f.scale <= 0.0 || u < 0 || v < 0 || u >= left_image_.width() || v >= left_image_.height()) return std::nullopt;
  // Pixel centres: pixel u spans [u, u + 1) in image coordinates.
  return QPointF(f.x0 + (u + 0.5) * f.scale, f.y0 + (v + 0.5) * f.scale);
}

std::optional<QPointF> StereoView::LeftLabelToImage(const QPointF& at) const {
  const Fit f = FitOf(left_image_.size(), left_->size());
  if (!has_images_ || f.scale <= 0.0) return std::nullopt;
  const double u = (at.x() - f.x0) / f.scale - 0.5, v = (at.y() - f.y0) / f.scale - 0.5;
  if (u < -0.5 || v < -0.5 || u > left_image_.width() - 0.5 || v > left_image_.height() - 0.5) return std::nullopt;
  return QPointF(u, v);
}

bool StereoView::eventFilter(QObject* watched, QEvent* event) {
  if (watched == left_ && event->type() == QEvent::MouseButtonRelease) {
    const auto* mouse = static_cast<QMouseEvent*>(event);
    if (mouse->button() == Qt::LeftButton) {
      if (const std::optional<QPointF> uv = LeftLabelToImage(mouse->localPos())) {
        emit leftImageClicked(frame_id_, uv->x(), uv->y());
        return true;
      }
    }
  }
  return QWidget::eventFilter(watched, event);
}

void StereoView::Rescale() {
  if (!has_images_) return;
  left_->setPixmap(QPixmap::fromImage(Overlaid(left_image_, true)).scaled(left_->size(), Qt::KeepAspectRatio, Qt::SmoothTransformation));
  right_->setPixmap(QPixmap::fromImage(Overlaid(right_image_, false)).scaled(right_->size(), Qt::KeepAspectRatio, Qt::SmoothTransformation));
}

}  // namespace rover::gui
