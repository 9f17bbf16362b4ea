#include "ground_station/gui/micro_camera_view.h"

#include <QImage>
#include <QLabel>
#include <QPixmap>
#include <QVBoxLayout>

namespace rover::gui {

MicroCameraView::MicroCameraView(QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  image_ = new QLabel("no close-up yet: run an image routine on a sample");
  image_->setAlignment(Qt::AlignCenter);
  image_->setMinimumSize(256, 256);
  caption_ = new QLabel;
  layout->addWidget(image_, 1);
  layout->addWidget(caption_);
}

void MicroCameraView::OnAck(const proto::CommandAck& ack) {
  if (!ack.has_arm_result() || ack.arm_result().micro_image_png().empty()) return;
  const std::string& png = ack.arm_result().micro_image_png();
  QImage picture;
  if (!picture.loadFromData(reinterpret_cast<const uchar*>(png.data()), static_cast<int>(png.size()), "PNG")) {
    caption_->setText("the rover sent a close-up that is not a readable PNG");
    return;
  }
  image_->setPixmap(QPixmap::fromImage(picture).scaled(image_->size(), Qt::KeepAspectRatio, Qt::SmoothTransformation));
  const auto& r = ack.arm_result();
  caption_->setText(QString("sample %1 at (%2, %3, %4) m, %5 s")
                        .arg(r.sample_id())
                        .arg(r.target_rover_m().x_m(), 0, 'f', 3)
                        .arg(r.target_rover_m().y_m(), 0, 'f', 3)
                        .arg(r.target_rover_m().z_m(), 0, 'f', 3)
                        .arg(r.duration_s(), 0, 'f', 1));
  has_image_ = true;
}

}  // namespace rover::gui
