#pragma once

#include <QWidget>

#include "proto/telemetry.pb.h"

class QTableWidget;

namespace rover::gui {

// Events from the rover (and the console's own notes), newest at the bottom, coloured by
// severity. Bounded, so a long session does not grow without limit.
class EventLog : public QWidget {
  Q_OBJECT

 public:
  explicit EventLog(QWidget* parent = nullptr);
  int count() const;
  QString TextAt(int row) const;

 public slots:
  void AddEvent(const rover::proto::Event& event);
  void AddNote(const QString& text, rover::proto::Severity severity = rover::proto::SEVERITY_ACTIVITY_LO);

 private:
  QTableWidget* table_;
};

}  // namespace rover::gui
