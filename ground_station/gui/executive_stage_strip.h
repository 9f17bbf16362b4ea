#pragma once

#include <QWidget>

#include "proto/autonomy.pb.h"

namespace rover::gui {

// The executive's cycle drawn as thesis fig. 3.31 lays it out: look, localize, segment, approach,
// sample, plan, drive, and back to look, with recover beside drive. The stage the cycle is in now
// is filled; the sample stages are greyed when the run has no sample module, and the plan box says
// whether it is the reactive avoider (roaming) or the potential-flow planner (a goal).
class ExecutiveStageStrip : public QWidget {
  Q_OBJECT

 public:
  explicit ExecutiveStageStrip(QWidget* parent = nullptr);

  void SetStage(proto::ExecutiveStage stage);
  // How the run was asked for: with a goal (planner) or roaming (avoider), with or without samples.
  void SetSwitches(bool goal, bool sampling);
  proto::ExecutiveStage stage() const { return stage_; }
  // The box drawn for `stage` (empty for idle and stopped, which have none); for tests.
  QRect BoxOf(proto::ExecutiveStage stage) const;
  QSize sizeHint() const override { return {640, 74}; }
  QSize minimumSizeHint() const override { return {420, 64}; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  proto::ExecutiveStage stage_ = proto::EXECUTIVE_STAGE_IDLE;
  bool goal_ = false;
  bool sampling_ = true;
};

// "look", "localize", ...: the stage's name for people.
QString StageName(proto::ExecutiveStage stage);

}  // namespace rover::gui
