#pragma once

#include <QWidget>

#include "ground_station/gui/command_sender.h"
#include "proto/autonomy.pb.h"
#include "proto/commands.pb.h"
#include "proto/telemetry.pb.h"

class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QProgressBar;
class QPushButton;
class QRadioButton;
class QSpinBox;

namespace rover::gui {

class ExecutiveStageStrip;
class ExecutiveStepLog;

// The executive (thesis fig. 3.31's command cycle run by the rover): its switches, Start and Stop,
// and what the cycle is doing, live from Telemetry.autonomy and the final ack's AutonomyStatus:
// running or how it ended, step / max, the stage in a strip of the cycle, the sample counts, the
// cache's fill and a per-step log of what was seen, decided and done.
//
// The switches: roam (reactive avoidance) or go to a goal (the potential-flow planner; the goal is
// the map's designated one or typed), the sample module (the server's default, off, acquire,
// image, abrade, deploy), max steps, a time limit, the interest threshold and beta (0: the rover's
// configured values), the planner. A 0 in a field is the proto's "the server's default".
class ExecutivePanel : public QWidget {
  Q_OBJECT

 public:
  explicit ExecutivePanel(CommandSender send, QWidget* parent = nullptr);

  // The autonomy_start the switches say now (what Start sends).
  proto::Command StartCommand() const;
  // Presses Start / Stop as the operator would; the command's sequence, 0 when none was sent.
  quint32 Start();
  quint32 Stop();
  quint32 last_start() const { return last_start_; }

  // What the panel shows; for tests and the status bar.
  QString state_text() const;
  QString step_text() const;
  int step_value() const;
  int step_maximum() const;
  QString counts_text() const;
  QString end_text() const;
  double cache_fill() const;
  proto::ExecutiveStage stage() const;
  ExecutiveStepLog* step_log() const { return log_; }
  ExecutiveStageStrip* stage_strip() const { return strip_; }
  bool start_enabled() const;
  bool stop_enabled() const;

 public slots:
  void ShowStatus(const rover::proto::AutonomyStatus& status);
  void OnTelemetry(const rover::proto::Telemetry& telemetry);
  void OnAck(const rover::proto::CommandAck& ack);
  // The map's designated goal: fills the goal fields (the mode stays as the operator set it).
  void SetGoal(double x_m, double y_m);
  // Whether this console may command (an observer's certificate may not): Start and Stop follow,
  // with `why` as their tooltip when they may not.
  void SetCanCommand(bool can, const QString& why = QString());

 private:
  QWidget* BuildSwitches();
  QWidget* BuildStatus();
  void UpdateSwitchStates();

  CommandSender send_;
  QRadioButton* roam_;
  QRadioButton* goal_;
  QDoubleSpinBox* goal_x_m_;
  QDoubleSpinBox* goal_y_m_;
  QDoubleSpinBox* goal_tolerance_m_;
  QComboBox* module_;
  QSpinBox* max_steps_;
  QDoubleSpinBox* max_duration_s_;
  QDoubleSpinBox* interest_threshold_;
  QDoubleSpinBox* beta_;
  QComboBox* planner_;
  QPushButton* start_;
  QPushButton* stop_;
  QLabel* state_;
  QProgressBar* steps_;
  ExecutiveStageStrip* strip_;
  QLabel* counts_;
  QProgressBar* cache_;
  QLabel* end_;
  ExecutiveStepLog* log_;
  quint32 last_start_ = 0;
  bool can_command_ = true;
  bool heard_running_ = false;
  quint32 last_step_ = 0;
};

}  // namespace rover::gui
