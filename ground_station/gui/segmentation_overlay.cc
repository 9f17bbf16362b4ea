#include "ground_station/gui/segmentation_overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include <QPainter>

namespace rover::gui {
namespace {

// A stage PNG as an 8-bit grey image; null when it is not a readable PNG.
QImage DecodeGrey(const std::string& png) {
  QImage image;
  if (png.empty() ||
      !image.loadFromData(reinterpret_cast<const uchar*>(png.data()), static_cast<int>(png.size()), "PNG")) {
    return {};
  }
  return image.convertToFormat(QImage::Format_Grayscale8);
}

// The set pixels of a mask in one colour, the rest transparent.
QImage Tinted(const QImage& mask, const QColor& colour, int threshold = 1) {
  QImage out(mask.size(), QImage::Format_ARGB32_Premultiplied);
  out.fill(Qt::transparent);
  const QRgb set = qPremultiply(colour.rgba());
  for (int y = 0; y < mask.height(); ++y) {
    const uchar* in = mask.constScanLine(y);
    auto* row = reinterpret_cast<QRgb*>(out.scanLine(y));
    for (int x = 0; x < mask.width(); ++x) {
      if (in[x] >= threshold) row[x] = set;
    }
  }
  return out;
}

}  // namespace

QColor SegmentationOverlay::TextureColor() { return QColor(255, 150, 0, 170); }
QColor SegmentationOverlay::RawEdgeColor() { return QColor(255, 240, 60); }
QColor SegmentationOverlay::EdgeColor() { return QColor(0, 220, 255, 200); }
QColor SegmentationOverlay::KeptColor() { return QColor(40, 230, 60, 200); }
QColor SegmentationOverlay::OfferedBlobColor() { return QColor(255, 40, 40); }
QColor SegmentationOverlay::RefusedBlobColor() { return QColor(230, 60, 230); }
QColor SegmentationOverlay::WorkspaceColor() { return QColor(70, 120, 255); }

bool SegmentationOverlay::Set(const proto::SegmentResult& result, QString* error) {
  Clear();
  auto fail = [&](const QString& why) {
    Clear();
    if (error) *error = why;
    return false;
  };
  if (result.texture_points_png().empty() && result.edges_png().empty() && result.kept_points_png().empty() &&
      result.blobs_png().empty()) {
    return fail("the segment result has no stage images (asked with skip_stage_images?)");
  }
  struct Layer {
    const std::string* png;
    QImage* image;
    const char* name;
  };
  const Layer layers[] = {{&result.texture_points_png(), &texture_, "texture points"},
                          {&result.edges_png(), &edges_, "edges"},
                          {&result.kept_points_png(), &kept_, "kept points"},
                          {&result.blobs_png(), &labels_, "blob labels"}};
  for (const Layer& layer : layers) {
    *layer.image = DecodeGrey(*layer.png);
    if (layer.image->isNull()) return fail(QString("the %1 stage is not a readable PNG").arg(layer.name));
    if (size_.isEmpty()) size_ = layer.image->size();
    if (layer.image->size() != size_) {
      return fail(QString("the %1 stage is %2x%3, the others %4x%5")
                      .arg(layer.name)
                      .arg(layer.image->width())
                      .arg(layer.image->height())
                      .arg(size_.width())
                      .arg(size_.height()));
    }
  }
  result_ = result;
  has_result_ = true;
  return true;
}

void SegmentationOverlay::Clear() {
  result_.Clear();
  texture_ = edges_ = kept_ = labels_ = QImage();
  size_ = QSize();
  has_result_ = false;
}

QImage SegmentationOverlay::RawEdges(const QImage& image) {
  const QImage grey = image.convertToFormat(QImage::Format_Grayscale8);
  QImage out(grey.size(), QImage::Format_Grayscale8);
  out.fill(0);
  for (int y = 0; y + 1 < grey.height(); ++y) {
    const uchar* row = grey.constScanLine(y);
    const uchar* below = grey.constScanLine(y + 1);
    uchar* o = out.scanLine(y);
    for (int x = 0; x + 1 < grey.width(); ++x) {
      o[x] = static_cast<uchar>(std::min(255, std::abs(row[x + 1] - row[x]) + std::abs(below[x] - row[x])));
    }
  }
  return out;
}

void SegmentationOverlay::Paint(QPainter& painter, const QImage& left, unsigned stages) const {
  if (!has_result_) return;
  painter.save();
  if (stages & kRawEdges) {
    // The raw difference as brightness of one colour: strong edges opaque, soil grain faint.
    const QImage raw = RawEdges(left);
    QImage layer(raw.size(), QImage::Format_ARGB32_Premultiplied);
    const QColor c = RawEdgeColor();
    for (int y = 0; y < raw.height(); ++y) {
      const uchar* in = raw.constScanLine(y);
      auto* row = reinterpret_cast<QRgb*>(layer.scanLine(y));
      for (int x = 0; x < raw.width(); ++x) {
        const int alpha = std::min(255, 4 * in[x]);
        row[x] = qPremultiply(qRgba(c.red(), c.green(), c.blue(), alpha));
      }
    }
    painter.drawImage(0, 0, layer);
  }
  if (stages & kTexturePoints) painter.drawImage(0, 0, Tinted(texture_, TextureColor()));
  if (stages & kEdges) painter.drawImage(0, 0, Tinted(edges_, EdgeColor()));
  if (stages & kKeptPoints) painter.drawImage(0, 0, Tinted(kept_, KeptColor()));

  const QTransform to_view = painter.transform();
  const double scale = std::max(1e-6, std::sqrt(std::abs(to_view.determinant())));
  QPen workspace(WorkspaceColor(), 1.5 / scale);
  painter.setPen(workspace);
  painter.setBrush(Qt::NoBrush);
  painter.drawRect(QRectF(result_.workspace_x0_px(), result_.workspace_y0_px(),
                          result_.workspace_x1_px() - static_cast<double>(result_.workspace_x0_px()),
                          result_.workspace_y1_px() - static_cast<double>(result_.workspace_y0_px())));
  if (stages & kBlobs) {
    // Each blob's outline: its labelled pixels with a neighbour outside it.
    QImage outline(labels_.size(), QImage::Format_ARGB32_Premultiplied);
    outline.fill(Qt::transparent);
    std::vector<QRgb> colour_of(256, qPremultiply(RefusedBlobColor().rgba()));
    for (const proto::SampleBlob& b : result_.blobs()) {
      if (b.number() < 256 && b.not_located_reason().empty()) colour_of[b.number()] = qPremultiply(OfferedBlobColor().rgba());
    }
    for (int y = 0; y < labels_.height(); ++y) {
      const uchar* row = labels_.constScanLine(y);
      const uchar* up = y > 0 ? labels_.constScanLine(y - 1) : nullptr;
      const uchar* down = y + 1 < labels_.height() ? labels_.constScanLine(y + 1) : nullptr;
      auto* o = reinterpret_cast<QRgb*>(outline.scanLine(y));
      for (int x = 0; x < labels_.width(); ++x) {
        const uchar n = row[x];
        if (n == 0) continue;
        const bool edge = x == 0 || x + 1 == labels_.width() || !up || !down || row[x - 1] != n || row[x + 1] != n ||
                          up[x] != n || down[x] != n;
        if (edge) o[x] = colour_of[n];
      }
    }
    painter.drawImage(0, 0, outline);
    // The numbers in view pixels, so they read at any zoom.
    painter.setTransform(QTransform());
    QFont font = painter.font();
    font.setBold(true);
    font.setPixelSize(13);
    painter.setFont(font);
    for (const proto::SampleBlob& b : result_.blobs()) {
      const bool offered = b.not_located_reason().empty();
      const QPointF centre = to_view.map(QPointF(b.u_px() + 0.5, b.v_px() + 0.5));
      const QPointF corner = to_view.map(QPointF(b.min_x_px() + b.width_px() + 1.0, b.min_y_px()));
      painter.setPen(QPen(offered ? OfferedBlobColor() : RefusedBlobColor(), 2));
      painter.drawLine(centre + QPointF(-4, 0), centre + QPointF(4, 0));
      painter.drawLine(centre + QPointF(0, -4), centre + QPointF(0, 4));
      const QString label = b.catalog_id() ? QString("%1 = s%2").arg(b.number()).arg(b.catalog_id()) : QString::number(b.number());
      const QRectF box(corner + QPointF(2, -2), QSizeF(painter.fontMetrics().horizontalAdvance(label) + 6, 17));
      painter.fillRect(box, QColor(0, 0, 0, 150));
      painter.drawText(box, Qt::AlignCenter, label);
    }
  }
  painter.restore();
}

std::optional<proto::SampleBlob> SegmentationOverlay::BlobAt(double u, double v) const {
  if (!has_result_ || !std::isfinite(u) || !std::isfinite(v)) return std::nullopt;
  const int x = static_cast<int>(std::lround(u)), y = static_cast<int>(std::lround(v));
  if (x >= 0 && y >= 0 && x < labels_.width() && y < labels_.height()) {
    const uchar n = labels_.constScanLine(y)[x];
    for (const proto::SampleBlob& b : result_.blobs()) {
      if (n != 0 && b.number() == n) return b;
    }
  }
  for (const proto::SampleBlob& b : result_.blobs()) {
    if (u >= b.min_x_px() - 0.5 && v >= b.min_y_px() - 0.5 && u <= b.min_x_px() + b.width_px() - 0.5 &&
        v <= b.min_y_px() + b.height_px() - 0.5) {
      return b;
    }
  }
  return std::nullopt;
}

}  // namespace rover::gui
