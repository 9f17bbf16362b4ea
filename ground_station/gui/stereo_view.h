#pragma once

#include <QImage>
#include <QWidget>

class QLabel;

namespace rover::gui {

// The left and right navigation camera images side by side; empty until the rover sends some.
class StereoView : public QWidget {
  Q_OBJECT

 public:
  explicit StereoView(QWidget* parent = nullptr);
  void SetImages(const QImage& left, const QImage& right);
  bool has_images() const { return has_images_; }

 protected:
  void resizeEvent(QResizeEvent* event) override;

 private:
  void Rescale();
  QLabel* left_;
  QLabel* right_;
  QImage left_image_;
  QImage right_image_;
  bool has_images_ = false;
};

}  // namespace rover::gui
