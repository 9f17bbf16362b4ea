#include "ground_station/gui/executive_step_log.h"

#include <cmath>
#include <iterator>

#include <QHeaderView>

namespace rover::gui {
namespace {
constexpr double kRadToDeg = 57.29577951308232;

QString PoseText(const proto::TrackPoint& p) {
  QString text = QString("(%1, %2) %3°").arg(p.x_m(), 0, 'f', 2).arg(p.y_m(), 0, 'f', 2).arg(p.yaw_rad() * kRadToDeg, 0, 'f', 0);
  if (p.has_truth()) {
    text += QString(", truth (%1, %2)").arg(p.true_x_m(), 0, 'f', 2).arg(p.true_y_m(), 0, 'f', 2);
  }
  return text;
}
}  // namespace

ExecutiveStepLog::ExecutiveStepLog(QWidget* parent) : QTableWidget(0, kColumns, parent) {
  setHorizontalHeaderLabels({"step", "pose (m, yaw)", "seen", "decided", "done", "compute ms"});
  horizontalHeader()->setSectionResizeMode(kSeen, QHeaderView::Stretch);
  horizontalHeader()->setSectionResizeMode(kDecided, QHeaderView::Stretch);
  horizontalHeader()->setSectionResizeMode(kDone, QHeaderView::Stretch);
  horizontalHeader()->setSectionResizeMode(kStep, QHeaderView::ResizeToContents);
  horizontalHeader()->setSectionResizeMode(kComputeMs, QHeaderView::ResizeToContents);
  horizontalHeader()->setSectionResizeMode(kPose, QHeaderView::ResizeToContents);
  verticalHeader()->setVisible(false);
  setEditTriggers(QAbstractItemView::NoEditTriggers);
  setSelectionMode(QAbstractItemView::NoSelection);
  setWordWrap(true);
}

void ExecutiveStepLog::Clear() {
  steps_.clear();
  setRowCount(0);
}

void ExecutiveStepLog::Merge(const google::protobuf::RepeatedPtrField<proto::ExecutiveStepRecord>& records) {
  // Rows run from the highest step down. A step past the newest shown goes in on top; a step
  // already shown is refreshed in place; an older one (a log joined mid-run, then an earlier
  // window) re-lays the table. Only rows that change are filled and measured, so a long run stays cheap.
  bool relayout = false;
  for (const proto::ExecutiveStepRecord& r : records) {
    auto it = steps_.find(r.step());
    if (it != steps_.end()) {
      if (it->second.SerializeAsString() == r.SerializeAsString()) continue;
      it->second = r;
      const int row = static_cast<int>(std::distance(steps_.upper_bound(r.step()), steps_.end()));
      Fill(row, r);
      continue;
    }
    const bool newest = steps_.empty() || r.step() > steps_.rbegin()->first;
    steps_[r.step()] = r;
    if (newest && !relayout) {
      insertRow(0);
      Fill(0, r);
    } else {
      relayout = true;
    }
  }
  while (static_cast<int>(steps_.size()) > kMaxRows) {
    steps_.erase(steps_.begin());
    if (!relayout) removeRow(rowCount() - 1);
  }
  if (!relayout) return;
  setRowCount(static_cast<int>(steps_.size()));
  int row = 0;
  for (auto it = steps_.rbegin(); it != steps_.rend(); ++it) Fill(row++, it->second);
}

void ExecutiveStepLog::Fill(int row, const proto::ExecutiveStepRecord& r) {
  auto set = [&](Column column, const QString& text, bool right = false) {
    auto* item = new QTableWidgetItem(text);
    item->setTextAlignment((right ? Qt::AlignRight : Qt::AlignLeft) | Qt::AlignVCenter);
    item->setToolTip(text);
    setItem(row, column, item);
  };
  set(kStep, QString::number(r.step()), true);
  set(kPose, PoseText(r.pose()));
  set(kSeen, QString::fromStdString(r.seen()));
  set(kDecided, QString::fromStdString(r.decided()));
  set(kDone, QString::fromStdString(r.done()));
  set(kComputeMs, std::isfinite(r.compute_ms()) ? QString::number(r.compute_ms(), 'f', 0) : QString("-"), true);
  resizeRowToContents(row);  // the sentences wrap
}

QString ExecutiveStepLog::TextAt(int row, Column column) const {
  const QTableWidgetItem* it = item(row, column);
  return it ? it->text() : QString();
}

}  // namespace rover::gui
