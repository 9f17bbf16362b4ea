#pragma once

#include <QWidget>

#include "proto/commands.pb.h"

class QLabel;

namespace rover::gui {

// The micro-camera's latest close-up (thesis 3.6: imaging a sample), taken from the final ack of
// an image routine, with what the routine reported about it.
class MicroCameraView : public QWidget {
  Q_OBJECT

 public:
  explicit MicroCameraView(QWidget* parent = nullptr);
  // Shows the close-up if the ack carries one; other acks are ignored.
  void OnAck(const proto::CommandAck& ack);
  bool has_image() const { return has_image_; }

 private:
  QLabel* image_;
  QLabel* caption_;
  bool has_image_ = false;
};

}  // namespace rover::gui
