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
  // The sample the arm routine buttons work on: the last one designated or picked (0: none yet).
  quint32 selected_sample() const { return selected_sample_; }
  QString selected_sample_text() const;

 public slots:
  // Asks the rover to designate a sample at a pixel of the left image of stereo frame `frame_id`.
  quint32 DesignateAt(quint64 frame_id, double u_px, double v_px);

  void OnAck(const rover::proto::CommandAck& ack);
  // Makes `id` the sample the arm's routines work on (picked again from the sample list);
  // `description` says what it is, e.g. where it lies.
  void SelectSample(quint32 id, const QString& description);

 signals:
  void requestFailed(const QString& why);
  void sampleSelected(quint32 id);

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
