#pragma once

#include <optional>

#include <QColor>
#include <QImage>
#include <QString>

#include "proto/segmentation.pb.h"

class QPainter;

namespace rover::gui {

// The stages of one segment result (thesis 3.5, figs. 3.18-3.22) as layers over the left image it
// was computed on: the texture points, the raw and the thresholded edges, the points kept where
// both agree, and the blobs with their numbers. The rover sends every stage but the raw edges,
// which the console computes from the left image with the segmenter's own difference
// (|I(x+1,y) - I(x,y)| + |I(x,y+1) - I(x,y)|, docs/segmentation.md step 2).
class SegmentationOverlay {
 public:
  enum Stage : unsigned {
    kTexturePoints = 1u << 0,
    kRawEdges = 1u << 1,
    kEdges = 1u << 2,
    kKeptPoints = 1u << 3,
    kBlobs = 1u << 4,
  };

  // Decodes the result's stage images. False (and the overlay empty, `error` saying why) when a
  // stage is not a readable PNG of one size, or the result has no stage images at all.
  bool Set(const proto::SegmentResult& result, QString* error);
  void Clear();
  bool empty() const { return !has_result_; }
  quint64 frame_id() const { return result_.frame_id(); }
  const proto::SegmentResult& result() const { return result_; }
  QSize size() const { return size_; }

  // Paints the chosen stages (a mask of Stage) in left-image pixel coordinates onto `painter`,
  // which draws on an image the size of `left` (the raw edges come from it).
  void Paint(QPainter& painter, const QImage& left, unsigned stages) const;

  // The blob under left-image pixel (u, v): the blob label image's number there, else the blob
  // whose box holds the point (a click between a small blob's points still hits it).
  std::optional<proto::SampleBlob> BlobAt(double u_px, double v_px) const;

  // The colours of the layers, for the legend and tests.
  static QColor TextureColor();
  static QColor RawEdgeColor();
  static QColor EdgeColor();
  static QColor KeptColor();
  static QColor OfferedBlobColor();  // located and collectable: a routine can take it
  static QColor RefusedBlobColor();  // not located, too small or too large
  static QColor WorkspaceColor();

  // The raw edge image of a grey image (saturating at 255), as the segmenter computes it.
  static QImage RawEdges(const QImage& grey);

 private:
  proto::SegmentResult result_;
  QImage texture_, edges_, kept_, labels_;
  QSize size_;
  bool has_result_ = false;
};

}  // namespace rover::gui
