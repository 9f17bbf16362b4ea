#pragma once

#include <optional>
#include <vector>

#include <QImage>
#include <QWidget>

#include "ground_station/gui/sample_book.h"
#include "ground_station/gui/segmentation_overlay.h"
#include "proto/imagery.pb.h"
#include "proto/segmentation.pb.h"

class QCheckBox;
class QLabel;

namespace rover::gui {

// The left and right navigation camera images side by side; empty until the rover sends some.
// The terrain map of the same frame can be overlaid: interesting points (grey), matched
// points coloured by the level that found them, and their matches in the right image. A click on
// the left image designates a sample there (thesis 2.4: scientists pick samples in the images).
// A segment result of the shown frame overlays its stages (texture points, raw and thresholded
// edges, kept points, numbered blobs; thesis figs. 3.18-3.22), and a click on a blob designates
// the blob (at its centroid). Designated samples are marked in the frame they were designated in.
class StereoView : public QWidget {
  Q_OBJECT

 public:
  explicit StereoView(QWidget* parent = nullptr);
  void SetImages(const QImage& left, const QImage& right);
  void SetPair(const proto::StereoPair& pair);
  void SetTerrainMap(const proto::TerrainMapData& map);
  // The stages and blobs of a segmentation, shown while its frame is; false (nothing shown, the
  // caption says why) when its stage images are unreadable.
  bool SetSegmentation(const proto::SegmentResult& result);
  // The samples to mark (those of other frames are not drawn), and the one the routines work on.
  void SetSamples(const std::vector<KnownSample>& samples, quint32 picked);
  // The stages drawn, a mask of SegmentationOverlay::Stage; for tests and scripts.
  void SetStages(unsigned stages);
  unsigned stages() const;
  const SegmentationOverlay& segmentation() const { return segmentation_; }
  // True while the shown frame's segmentation is drawn.
  bool showing_segmentation() const;
  bool has_images() const { return has_images_; }
  quint64 frame_id() const { return frame_id_; }
  // Where image pixel (u, v) of the left image is drawn, in the left label's coordinates, and back;
  // nothing when no image is shown or the point is outside it.
  std::optional<QPointF> LeftImageToLabel(double u, double v) const;
  std::optional<QPointF> LeftLabelToImage(const QPointF& at) const;
  QWidget* left_label() const;

 signals:
  // A click on the left image: on a blob, at the blob's centroid.
  void leftImageClicked(quint64 frame_id, double u_px, double v_px);
  void segmentationProblem(const QString& why);

 protected:
  void resizeEvent(QResizeEvent* event) override;
  bool eventFilter(QObject* watched, QEvent* event) override;

 private:
  void Rescale();
  QImage Overlaid(const QImage& base, bool left) const;
  // The part of the left image shown: all of it, or the workspace and round it when zoomed.
  QRect LeftViewRect() const;
  QPixmap Decorated(const QImage& overlaid, const QSize& label, bool left) const;
  QLabel* left_;
  QLabel* right_;
  QLabel* caption_;
  QCheckBox* overlay_;
  QCheckBox* zoom_;
  std::vector<std::pair<QCheckBox*, unsigned>> stage_boxes_;
  SegmentationOverlay segmentation_;
  std::vector<KnownSample> samples_;
  quint32 picked_ = 0;
  QImage left_image_;
  QImage right_image_;
  proto::TerrainMapData map_;
  quint64 frame_id_ = 0;
  bool has_images_ = false;
};

}  // namespace rover::gui
