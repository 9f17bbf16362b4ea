#pragma once

#include <map>

#include <QWidget>

#include "proto/commands.pb.h"

class QDoubleSpinBox;
class QLabel;
class QTableWidget;

namespace rover::gui {

class LinkBridge;

// Asks the rover for routines and shows every command's progress through its life cycle
// (QUEUED, EXECUTING n%, then COMPLETED / FAILED / CANCELLED / REJECTED with the reason).
class RoutinesPanel : public QWidget {
  Q_OBJECT

 public:
  explicit RoutinesPanel(LinkBridge* link, QWidget* parent = nullptr);

  // Sends a command and adds its row; returns the sequence, 0 when it could not be sent.
  quint32 Request(const proto::Command& command, const QString& description);
  int row_count() const;
  // The state text shown for this client's command `sequence`, e.g. "COMPLETED"; for tests.
  QString StateOf(quint32 sequence) const;

 public slots:
  void OnAck(const rover::proto::CommandAck& ack);

 signals:
  void requestFailed(const QString& why);

 private:
  int RowFor(quint32 client_id, quint32 sequence, const QString& description);

  LinkBridge* link_;
  QDoubleSpinBox* distance_m_;
  QDoubleSpinBox* angle_deg_;
  QTableWidget* table_;
  std::map<std::pair<quint32, quint32>, int> rows_;  // (client, sequence) -> row
};

}  // namespace rover::gui
