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
  // The sample the arm routine buttons work on: the last one designated (0: none yet).
  quint32 selected_sample() const { return selected_sample_; }

 public slots:
  // Asks the rover to designate a sample at a pixel of the left image of stereo frame `frame_id`.
  quint32 DesignateAt(quint64 frame_id, double u_px, double v_px);

  void OnAck(const rover::proto::CommandAck& ack);

 signals:
  void requestFailed(const QString& why);

 private:
  int RowFor(quint32 client_id, quint32 sequence, const QString& description);

  LinkBridge* link_;
  QDoubleSpinBox* distance_m_;
  QDoubleSpinBox* angle_deg_;
  QTableWidget* table_;
  QLabel* sample_label_;
  QWidget* sample_buttons_;
  quint32 selected_sample_ = 0;
  std::map<std::pair<quint32, quint32>, int> rows_;  // (client, sequence) -> row
};

}  // namespace rover::gui
