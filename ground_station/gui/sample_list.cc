#include "ground_station/gui/sample_list.h"

#include <QHeaderView>
#include <QTableWidget>
#include <QVBoxLayout>

#include "ground_station/gui/sample_book.h"

namespace rover::gui {

SampleList::SampleList(SampleBook* book, QWidget* parent) : QWidget(parent), book_(book) {
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(2, 2, 2, 2);
  table_ = new QTableWidget(0, kColumns);
  table_->setHorizontalHeaderLabels({"sample", "at (x, y) m", "size cm", "H, D, V", "interest", "seen in"});
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->horizontalHeader()->setStretchLastSection(true);
  table_->verticalHeader()->setVisible(false);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table_->setSelectionBehavior(QAbstractItemView::SelectRows);
  table_->setSelectionMode(QAbstractItemView::SingleSelection);
  table_->setToolTip("click a sample to pick it for the arm's routines");
  layout->addWidget(table_);
  connect(table_, &QTableWidget::cellClicked, this, [this](int row, int) {
    const quint32 id = IdAt(row);
    if (id == 0) return;
    SetPicked(id);
    emit samplePicked(id);
  });
  connect(book_, &SampleBook::changed, this, &SampleList::Refresh);
  Refresh();
}

int SampleList::row_count() const { return table_->rowCount(); }

quint32 SampleList::IdAt(int row) const {
  const QTableWidgetItem* item = table_->item(row, kSample);
  return item ? item->data(Qt::UserRole).toUInt() : 0;
}

bool SampleList::Pick(quint32 id) {
  for (int row = 0; row < table_->rowCount(); ++row) {
    if (IdAt(row) != id) continue;
    emit table_->cellClicked(row, kSample);
    return true;
  }
  return false;
}

void SampleList::SetPicked(quint32 id) {
  picked_ = id;
  for (int row = 0; row < table_->rowCount(); ++row) {
    const bool picked = IdAt(row) == id;
    for (int c = 0; c < kColumns; ++c) {
      if (QTableWidgetItem* item = table_->item(row, c)) item->setBackground(picked ? QColor(255, 236, 150) : QBrush());
    }
  }
}

void SampleList::Refresh() {
  const std::vector<KnownSample> samples = book_->designated();
  table_->setRowCount(static_cast<int>(samples.size()));
  for (int row = 0; row < static_cast<int>(samples.size()); ++row) {
    const KnownSample& s = samples[row];
    const proto::CachedSampleRecord& r = s.record;
    auto set = [&](int column, const QString& text) { table_->setItem(row, column, new QTableWidgetItem(text)); };
    set(kSample, QString("sample %1").arg(s.id));
    table_->item(row, kSample)->setData(Qt::UserRole, s.id);
    set(kWhere, QString("(%1, %2)").arg(r.found_world_m().x(), 0, 'f', 2).arg(r.found_world_m().y(), 0, 'f', 2));
    set(kSize, r.diameter_m() > 0 ? QString::number(100.0 * r.diameter_m(), 'f', 1) : QString("-"));
    const bool has_signature = r.h() != 0 || r.d() != 0 || r.v() != 0;
    set(kSignature, has_signature ? QString("%1, %2, %3").arg(r.h(), 0, 'f', 2).arg(r.d(), 0, 'f', 2).arg(r.v(), 0, 'f', 2)
                                  : QString("- (clicked)"));
    set(kInterest, s.interest ? QString::number(*s.interest, 'f', 2) : QString("-"));
    set(kSeen, s.mark ? QString("frame %1 (%2, %3)").arg(s.mark->frame_id).arg(s.mark->u_px, 0, 'f', 0).arg(s.mark->v_px, 0, 'f', 0)
                      : QString("-"));
  }
  SetPicked(picked_);
}

}  // namespace rover::gui
