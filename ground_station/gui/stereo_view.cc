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
  // The segmentation's stages, each in its own colour (the boxes say which).
  auto* stages = new QHBoxLayout;
  stages->addWidget(new QLabel("segmentation:"));
  struct StageBox {
    const char* text;
    unsigned stage;
    QColor colour;
    bool on;
  };
  const StageBox boxes[] = {
      {"texture points", SegmentationOverlay::kTexturePoints, SegmentationOverlay::TextureColor(), true},
      {"raw edges", SegmentationOverlay::kRawEdges, SegmentationOverlay::RawEdgeColor(), false},
      {"edges", SegmentationOverlay::kEdges, SegmentationOverlay::EdgeColor(), true},
      {"kept points", SegmentationOverlay::kKeptPoints, SegmentationOverlay::KeptColor(), true},
      {"blobs", SegmentationOverlay::kBlobs, SegmentationOverlay::OfferedBlobColor(), true},
  };
  for (const StageBox& b : boxes) {
    auto* box = new QCheckBox(b.text);
    box->setChecked(b.on);
    QColor c = b.colour;
    c.setAlpha(255);
    box->setStyleSheet(QString("QCheckBox { color: %1; font-weight: bold; }").arg(c.darker(130).name()));
    stages->addWidget(box);
    stage_boxes_.emplace_back(box, b.stage);
    connect(box, &QCheckBox::toggled, this, [this] { Rescale(); });
  }
  zoom_ = new QCheckBox("zoom to the workspace");
  zoom_->setToolTip("show the arm's workspace (blue) and round it, enlarged, while a segmentation is shown");
  zoom_->setChecked(true);
  stages->addWidget(zoom_);
  connect(zoom_, &QCheckBox::toggled, this, [this] { Rescale(); });
  stages->addStretch(1);
  layout->addLayout(stages);
}

bool StereoView::SetSegmentation(const proto::SegmentResult& result) {
  QString why;
  if (!segmentation_.Set(result, &why)) {
    caption_->setText("segmentation not shown: " + why);
    emit segmentationProblem(why);
    Rescale();
    return false;
  }
  Rescale();
  return true;
}

void StereoView::SetSamples(const std::vector<KnownSample>& samples, quint32 picked) {
  samples_ = samples;
  picked_ = picked;
  Rescale();
}

void StereoView::SetStages(unsigned stages) {
  for (auto& [box, stage] : stage_boxes_) box->setChecked((stages & stage) != 0);
}

unsigned StereoView::stages() const {
  unsigned out = 0;
  for (const auto& [box, stage] : stage_boxes_) out |= box->isChecked() ? stage : 0u;
  return out;
}

bool StereoView::showing_segmentation() const {
  return has_images_ && !segmentation_.empty() && segmentation_.frame_id() == frame_id_ &&
         segmentation_.size() == left_image_.size();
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

QRect StereoView::LeftViewRect() const {
  const QRect whole(QPoint(0, 0), left_image_.size());
  if (!zoom_->isChecked() || !showing_segmentation()) return whole;
  // The workspace with a margin of a third of its size round it, inside the image.
  const auto& r = segmentation_.result();
  const int w = static_cast<int>(r.workspace_x1_px()) - static_cast<int>(r.workspace_x0_px());
  const int h = static_cast<int>(r.workspace_y1_px()) - static_cast<int>(r.workspace_y0_px());
  if (w <= 0 || h <= 0) return whole;
  const QRect zoomed = QRect(r.workspace_x0_px() - w / 3, r.workspace_y0_px() - h / 3, w + 2 * (w / 3), h + 2 * (h / 3)) & whole;
  return zoomed.isEmpty() ? whole : zoomed;
}

std::optional<QPointF> StereoView::LeftImageToLabel(double u, double v) const {
  const QRect view = LeftViewRect();
  const Fit f = FitOf(view.size(), left_->size());
  if (!has_images_ || f.scale <= 0.0 || u < view.left() || v < view.top() || u >= view.left() + view.width() ||
      v >= view.top() + view.height()) {
    return std::nullopt;
  }
  // Pixel centres: pixel u spans [u, u + 1) in image coordinates.
  return QPointF(f.x0 + (u - view.left() + 0.5) * f.scale, f.y0 + (v - view.top() + 0.5) * f.scale);
}

std::optional<QPointF> StereoView::LeftLabelToImage(const QPointF& at) const {
  const QRect view = LeftViewRect();
  const Fit f = FitOf(view.size(), left_->size());
  if (!has_images_ || f.scale <= 0.0) return std::nullopt;
  const double u = view.left() + (at.x() - f.x0) / f.scale - 0.5, v = view.top() + (at.y() - f.y0) / f.scale - 0.5;
  if (u < view.left() - 0.5 || v < view.top() - 0.5 || u > view.left() + view.width() - 0.5 || v > view.top() + view.height() - 0.5) {
    return std::nullopt;
  }
  return QPointF(u, v);
}

bool StereoView::eventFilter(QObject* watched, QEvent* event) {
  if (watched == left_ && event->type() == QEvent::MouseButtonRelease) {
    const auto* mouse = static_cast<QMouseEvent*>(event);
    if (mouse->button() == Qt::LeftButton) {
      if (const std::optional<QPointF> uv = LeftLabelToImage(mouse->localPos())) {
        std::optional<proto::SampleBlob> blob;
        if (showing_segmentation() && (stages() & SegmentationOverlay::kBlobs)) blob = segmentation_.BlobAt(uv->x(), uv->y());
        if (blob) {
          emit leftImageClicked(frame_id_, blob->u_px(), blob->v_px());
        } else {
          emit leftImageClicked(frame_id_, uv->x(), uv->y());
        }
        return true;
      }
    }
  }
  return QWidget::eventFilter(watched, event);
}

QPixmap StereoView::Decorated(const QImage& overlaid, const QSize& label, bool left) const {
  const QRect view = left ? LeftViewRect() : QRect(QPoint(0, 0), overlaid.size());
  QPixmap pixmap = QPixmap::fromImage(overlaid.copy(view)).scaled(label, Qt::KeepAspectRatio, Qt::SmoothTransformation);
  if (pixmap.isNull() || view.width() <= 0) return pixmap;
  const double scale = static_cast<double>(pixmap.width()) / view.width();
  QPainter painter(&pixmap);
  painter.setRenderHint(QPainter::Antialiasing);
  painter.scale(scale, scale);
  painter.translate(-view.left(), -view.top());
  if (left && showing_segmentation()) segmentation_.Paint(painter, left_image_, stages());
  // The designated samples of this frame: a ring and the id, the picked one thicker and yellow.
  painter.resetTransform();
  QFont font = painter.font();
  font.setBold(true);
  font.setPixelSize(12);
  painter.setFont(font);
  for (const KnownSample& s : samples_) {
    if (!s.mark || s.mark->frame_id != frame_id_) continue;
    QPointF at(s.mark->u_px, s.mark->v_px);
    if (!left) {
      if (!s.mark->right_px) continue;
      at = QPointF(s.mark->right_px->first, s.mark->right_px->second);
    }
    const QPointF p((at.x() - view.left() + 0.5) * scale, (at.y() - view.top() + 0.5) * scale);
    const bool picked = s.id == picked_;
    const QColor colour = s.cached ? QColor(170, 170, 170) : picked ? QColor(255, 225, 0) : QColor(255, 255, 255);
    painter.setPen(QPen(QColor(0, 0, 0, 160), picked ? 5 : 4));
    painter.setBrush(Qt::NoBrush);
    painter.drawEllipse(p, 9, 9);
    painter.setPen(QPen(colour, picked ? 3 : 2));
    painter.drawEllipse(p, 9, 9);
    // A blob drawn with its number already names its sample.
    bool named = false;
    if (left && showing_segmentation() && (stages() & SegmentationOverlay::kBlobs)) {
      for (const auto& b : segmentation_.result().blobs()) named = named || b.catalog_id() == s.id;
    }
    if (!named) painter.drawText(p + QPointF(-24, -12), QString("s%1").arg(s.id));
  }
  return pixmap;
}

void StereoView::Rescale() {
  if (!has_images_) return;
  left_->setPixmap(Decorated(Overlaid(left_image_, true), left_->size(), true));
  right_->setPixmap(Decorated(Overlaid(right_image_, false), right_->size(), false));
}

}  // namespace rover::gui
