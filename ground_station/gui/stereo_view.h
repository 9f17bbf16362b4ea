#pragma once

#include <optional>

#include <QImage>
#include <QWidget>

#include "proto/imagery.pb.h"

class QCheckBox;
class QLabel;

namespace rover::gui {

// The left and right navigation camera images side by side; empty until the rover sends some.
// The terrain map of the same frame can be overlaid: interesting points (grey), matched
// points coloured by the level that found them, and their matches in the right image. A click on
// the left image designates a sample there (thesis 2.4: scientists pick samples in the images).
class StereoView : public QWidget {
  Q_OBJECT

 public:
  explicit StereoView(QWidget* parent = nullptr);
  void SetImages(const QImage& left, const QImage& right);
  void SetPair(const proto::StereoPair& pair);
  void SetTerrainMap(const proto::TerrainMapData& map);
  bool has_images() const { return has_images_; }
  quint64 frame_id() const { return frame_id_; }
  // Where image pixel (u, v) of the left image is drawn, in the left label's coordinates, and back;
  // nothing when no image is shown or the point is outside it.
  std::optional<QPointF> LeftImageToLabel(double u, double v) const;
  std::optional<QPointF> LeftLabelToImage(const QPointF& at) const;
  QWidget* left_label() const;

 signals:
  void leftImageClicked(quint64 frame_id, double u_px, double v_px);

 protected:
  void resizeEvent(QResizeEvent* event) override;
  bool eventFilter(QObject* watched, QEvent* event) override;

 private:
  void Rescale();
  QImage Overlaid(const QImage& base, bool left) const;
  QLabel* left_;
  QLabel* right_;
  QLabel* caption_;
  QCheckBox* overlay_;
  QImage left_image_;
  QImage right_image_;
  proto::TerrainMapData map_;
  quint64 frame_id_ = 0;
  bool has_images_ = false;
};

}  // namespace rover::gui
