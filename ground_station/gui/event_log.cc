#include "ground_station/gui/event_log.h"

#include <QDateTime>
#include <QHeaderView>
#include <QTableWidget>
#include <QVBoxLayout>

namespace rover::gui {
namespace {
constexpr int kMaxRows = 2000;

QColor SeverityColor(proto::Severity s) {
  switch (s) {
    case proto::SEVERITY_FATAL: return QColor(255, 160, 160);
    case proto::SEVERITY_WARNING_HI: return QColor(255, 200, 170);
    case proto::SEVERITY_WARNING_LO: return QColor(255, 240, 180);
    case proto::SEVERITY_COMMAND: return QColor(210, 225, 255);
    default: return QColor(255, 255, 255);
  }
}
}  // namespace

EventLog::EventLog(QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  table_ = new QTableWidget(0, 4);
  table_->setHorizontalHeaderLabels({"time", "severity", "source", "text"});
  table_->horizontalHeader()->setSectionResizeMode(3, QHeaderView::Stretch);
  table_->setColumnWidth(0, 70);
  table_->setColumnWidth(1, 92);
  table_->setColumnWidth(2, 66);
  setMinimumWidth(420);
  table_->verticalHeader()->setDefaultSectionSize(20);
  table_->verticalHeader()->setVisible(false);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  layout->addWidget(table_);
}

int EventLog::count() const { return table_->rowCount(); }

QString EventLog::TextAt(int row) const {
  auto* item = table_->item(row, 3);
  return item ? item->text() : QString();
}

void EventLog::AddEvent(const proto::Event& event) {
  if (table_->rowCount() >= kMaxRows) table_->removeRow(0);
  const int row = table_->rowCount();
  table_->insertRow(row);
  QString severity = QString::fromStdString(proto::Severity_Name(event.severity()));
  severity.remove("SEVERITY_");
  const QString values[] = {QDateTime::currentDateTime().toString("HH:mm:ss"), severity,
                            QString::fromStdString(event.source()), QString::fromStdString(event.text())};
  for (int c = 0; c < 4; ++c) {
    auto* item = new QTableWidgetItem(values[c]);
    item->setBackground(SeverityColor(event.severity()));
    table_->setItem(row, c, item);
  }
  table_->scrollToBottom();
}

void EventLog::AddNote(const QString& text, proto::Severity severity) {
  proto::Event event;
  event.set_severity(severity);
  event.set_source("console");
  event.set_text(text.toStdString());
  AddEvent(event);
}

}  // namespace rover::gui
