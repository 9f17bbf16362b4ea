#include "ground_station/gui/cache_panel.h"

#include <algorithm>
#include <cmath>

#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPainter>
#include <QPainterPath>
#include <QTableWidget>
#include <QVBoxLayout>

#include "ground_station/gui/sample_book.h"

namespace rover::gui {

// The cache can of fig. 3.24, seen from the side, filled from the bottom.
class CacheGauge : public QWidget {
 public:
  explicit CacheGauge(QWidget* parent = nullptr) : QWidget(parent) { setFixedSize(64, 110); }
  void SetFraction(double f) {
    fraction_ = std::isfinite(f) ? std::clamp(f, 0.0, 1.0) : 0.0;
    update();
  }
  double fraction() const { return fraction_; }

 protected:
  void paintEvent(QPaintEvent*) override {
    QPainter p(this);
    p.setRenderHint(QPainter::Antialiasing);
    const QRectF body(8, 12, width() - 16, height() - 24);
    const double lid = 10.0;
    // The filled part, up to the fraction's height, with its elliptic top.
    const double top = body.bottom() - fraction_ * body.height();
    QPainterPath fill;
    fill.moveTo(body.left(), top);
    fill.lineTo(body.left(), body.bottom());
    fill.arcTo(QRectF(body.left(), body.bottom() - lid / 2, body.width(), lid), 180, 180);
    fill.lineTo(body.right(), top);
    fill.arcTo(QRectF(body.left(), top - lid / 2, body.width(), lid), 0, -180);
    const QColor soil = fraction_ > 0.9 ? QColor(200, 70, 50) : QColor(176, 120, 80);
    p.setPen(Qt::NoPen);
    p.setBrush(soil);
    p.drawPath(fill);
    if (fraction_ > 0) {
      p.setBrush(soil.lighter(125));
      p.drawEllipse(QRectF(body.left(), top - lid / 2, body.width(), lid));
    }
    // The can's walls and rims, and its cross markings (the sample return rover's target).
    p.setBrush(Qt::NoBrush);
    p.setPen(QPen(QColor(60, 60, 60), 2));
    p.drawEllipse(QRectF(body.left(), body.top() - lid / 2, body.width(), lid));
    p.drawLine(QPointF(body.left(), body.top()), QPointF(body.left(), body.bottom()));
    p.drawLine(QPointF(body.right(), body.top()), QPointF(body.right(), body.bottom()));
    p.drawArc(QRectF(body.left(), body.bottom() - lid / 2, body.width(), lid), 180 * 16, 180 * 16);
    p.setPen(QPen(QColor(20, 20, 20), 1));
    p.drawText(QRectF(0, body.center().y() - 8, width(), 16), Qt::AlignCenter,
               QString("%1%").arg(100.0 * fraction_, 0, 'f', 0));
  }

 private:
  double fraction_ = 0.0;
};

CachePanel::CachePanel(SampleBook* book, QWidget* parent) : QWidget(parent), book_(book) {
  auto* layout = new QHBoxLayout(this);
  layout->setContentsMargins(2, 2, 2, 2);
  auto* left = new QVBoxLayout;
  gauge_ = new CacheGauge;
  gauge_->setToolTip("the cache's volume used (the estimate from the samples' sizes)");
  caption_ = new QLabel("cache: no telemetry yet");
  caption_->setWordWrap(true);
  caption_->setFixedWidth(96);
  left->addWidget(gauge_, 0, Qt::AlignHCenter);
  left->addWidget(caption_);
  left->addStretch(1);
  layout->addLayout(left);
  table_ = new QTableWidget(0, kColumns);
  table_->setHorizontalHeaderLabels({"sample", "close-up", "H", "D", "V", "pixels", "cm³", "filled cm³", "found at (x, y) m",
                                     "at s"});
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->horizontalHeader()->setStretchLastSection(true);
  table_->verticalHeader()->setVisible(false);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table_->setSelectionMode(QAbstractItemView::NoSelection);
  table_->setIconSize(QSize(40, 40));
  table_->horizontalHeaderItem(kArea)->setToolTip("the blob's pixel area in the left image");
  table_->horizontalHeaderItem(kVolume)->setToolTip("the sample's estimated solid volume");
  table_->horizontalHeaderItem(kFilled)->setToolTip("the cache volume it took (its bulk, packing included)");
  table_->horizontalHeaderItem(kWhen)->setToolTip("rover time when it was found");
  table_->verticalHeader()->setDefaultSectionSize(44);
  layout->addWidget(table_, 1);
  connect(book_, &SampleBook::changed, this, &CachePanel::Refresh);
  Refresh();
}

int CachePanel::row_count() const { return table_->rowCount(); }
double CachePanel::gauge_fraction() const { return gauge_->fraction(); }
QString CachePanel::gauge_text() const { return caption_->text(); }

QString CachePanel::TextAt(int row, int column) const {
  const QTableWidgetItem* item = table_->item(row, column);
  return item ? item->text() : QString();
}

bool CachePanel::HasCloseUpAt(int row) const {
  const QTableWidgetItem* item = table_->item(row, kCloseUp);
  return item && !item->icon().isNull();
}

void CachePanel::Refresh() {
  const proto::SampleCacheRecord& cache = book_->cache();
  gauge_->SetFraction(book_->cache_fill_fraction());
  if (book_->has_cache()) {
    caption_->setText(QString("%1 of %2 cm³ used, %3 sample(s)")
                          .arg(1e6 * cache.used_m3(), 0, 'f', 1)
                          .arg(1e6 * cache.volume_m3(), 0, 'f', 0)
                          .arg(cache.samples_size()));
  } else {
    caption_->setText(QString("%1% used").arg(100.0 * book_->cache_fill_fraction(), 0, 'f', 0));
  }
  const std::vector<KnownSample> samples = book_->cached();
  table_->setRowCount(static_cast<int>(samples.size()));
  for (int row = 0; row < static_cast<int>(samples.size()); ++row) {
    const KnownSample& s = samples[row];
    const proto::CachedSampleRecord& r = s.record;
    auto set = [&](int column, const QString& text) {
      auto* item = new QTableWidgetItem(text);
      item->setTextAlignment(column == kSample || column == kWhere ? Qt::AlignLeft | Qt::AlignVCenter : Qt::AlignRight | Qt::AlignVCenter);
      table_->setItem(row, column, item);
    };
    set(kSample, QString("sample %1").arg(s.id));
    set(kH, QString::number(r.h(), 'f', 3));
    set(kD, QString::number(r.d(), 'f', 3));
    set(kV, QString::number(r.v(), 'f', 3));
    set(kArea, r.area_px() ? QString::number(r.area_px()) : QString("-"));
    set(kVolume, QString::number(1e6 * r.volume_m3(), 'f', 1));
    set(kFilled, QString::number(1e6 * r.bulk_volume_m3(), 'f', 1));
    set(kWhere, QString("(%1, %2)").arg(r.found_world_m().x(), 0, 'f', 2).arg(r.found_world_m().y(), 0, 'f', 2));
    set(kWhen, r.found_time_s() > 0 ? QString::number(r.found_time_s(), 'f', 0) : QString("-"));
    const QImage close_up = book_->CloseUp(s.id);
    auto* picture = new QTableWidgetItem(close_up.isNull() ? QString("none") : QString());
    if (!close_up.isNull()) {
      picture->setIcon(QIcon(QPixmap::fromImage(close_up.scaled(80, 80, Qt::KeepAspectRatio, Qt::SmoothTransformation))));
      picture->setToolTip("the micro-camera's close-up (full size in the Micro-camera tab)");
    }
    table_->setItem(row, kCloseUp, picture);
  }
}

}  // namespace rover::gui
