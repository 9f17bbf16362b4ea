#pragma once

#include <QWidget>

#include "ground_station/gui/command_sender.h"
#include "proto/commands.pb.h"

class QDoubleSpinBox;
class QLabel;
class QProgressBar;
class QPushButton;

namespace rover::gui {

// The soil trench (thesis 3.6, dig_trench): its start in the rover's frame (x forward, y left, on
// the ground), its length (dug towards the arm's base along the arm's plane) and depth, a Dig
// button, the routine's progress from its acks and its result (depth reached, volume, passes,
// peak strain) or why it was refused. The ranges are the rover's defaults (length up to 25 cm,
// depth up to 6 cm; manipulation.trench): the rover checks the request against its own.
class TrenchPanel : public QWidget {
  Q_OBJECT

 public:
  explicit TrenchPanel(CommandSender send, QWidget* parent = nullptr);

  // The dig_trench the fields say now (what Dig sends).
  proto::Command DigCommand() const;
  // Presses Dig; the command's sequence, 0 when none was sent.
  quint32 Dig();
  quint32 last_dig() const { return last_dig_; }
  int progress_pct() const;
  QString result_text() const;

 public slots:
  void OnAck(const rover::proto::CommandAck& ack);
  void SetCanCommand(bool can, const QString& why = QString());

 private:
  CommandSender send_;
  QDoubleSpinBox* x_m_;
  QDoubleSpinBox* y_m_;
  QDoubleSpinBox* length_m_;
  QDoubleSpinBox* depth_m_;
  QPushButton* dig_;
  QProgressBar* progress_;
  QLabel* result_;
  quint32 last_dig_ = 0;
};

}  // namespace rover::gui
