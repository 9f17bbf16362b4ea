#include "ground_station/gui/stereo_view.h"

#include <QHBoxLayout>
#include <QLabel>
#include <QPixmap>

namespace rover::gui {

StereoView::StereoView(QWidget* parent) : QWidget(parent) {
  auto* layout = new QHBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  for (QLabel** label : {&left_, &right_}) {
    *label = new QLabel("no stereo images yet");
    (*label)->setAlignment(Qt::AlignCenter);
    (*label)->setMinimumSize(160, 120);
    (*label)->setStyleSheet("QLabel { background: #202020; color: #909090; }");
    layout->addWidget(*label, 1);
  }
  left_->setToolTip("left navigation camera");
  right_->setToolTip("right navigation camera");
}

void StereoView::SetImages(const QImage& left, const QImage& right) {
  left_image_ = left;
  right_image_ = right;
  has_images_ = !left.isNull() && !right.isNull();
  Rescale();
}

void StereoView::resizeEvent(QResizeEvent* event) {
  QWidget::resizeEvent(event);
  Rescale();
}

void StereoView::Rescale() {
  if (!has_images_) return;
  left_->setPixmap(QPixmap::fromImage(left_image_).scaled(left_->size(), Qt::KeepAspectRatio, Qt::SmoothTransformation));
  right_->setPixmap(QPixmap::fromImage(right_image_).scaled(right_->size(), Qt::KeepAspectRatio, Qt::SmoothTransformation));
}

}  // namespace rover::gui
