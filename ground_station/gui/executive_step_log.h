#pragma once

#include <map>

#include <QTableWidget>

#include "proto/autonomy.pb.h"

namespace rover::gui {

// The executive's per-step log: a row per cycle (step, pose, what was seen, decided and done, the
// cycle's compute), newest at the top. The telemetry carries only the last few steps
// (ExecutiveOptions.log_length); the log keeps every step it has heard of the current run, so the
// whole run stays readable, and starts again when a new run does.
class ExecutiveStepLog : public QTableWidget {
  Q_OBJECT

 public:
  enum Column { kStep, kPose, kSeen, kDecided, kDone, kComputeMs, kColumns };
  // More than the longest run AutonomyStart allows (2000 steps), so nothing of a run is dropped.
  static constexpr int kMaxRows = 2000;

  explicit ExecutiveStepLog(QWidget* parent = nullptr);

  // Adds the records not shown yet (and refreshes those that are, by step number).
  void Merge(const google::protobuf::RepeatedPtrField<proto::ExecutiveStepRecord>& records);
  void Clear();
  QString TextAt(int row, Column column) const;

 private:
  void Fill(int row, const proto::ExecutiveStepRecord& record);

  std::map<quint32, proto::ExecutiveStepRecord> steps_;
};

}  // namespace rover::gui
