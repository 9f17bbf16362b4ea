#pragma once

#include <QWidget>

class QLabel;
class QTableWidget;

namespace rover::gui {

class SampleBook;

// The sample cache as thesis fig. 3.24 shows it: a can filled to the volume used, and a row per
// cached sample with its H, D, V texture signature, pixel area, the volume it filled, where and
// when it was found, and its micro-camera close-up when one was taken. Live from the telemetry.
class CachePanel : public QWidget {
  Q_OBJECT

 public:
  explicit CachePanel(SampleBook* book, QWidget* parent = nullptr);
  int row_count() const;
  // The gauge's fill, 0-1, and its caption; for tests.
  double gauge_fraction() const;
  QString gauge_text() const;
  QString TextAt(int row, int column) const;
  bool HasCloseUpAt(int row) const;

  enum Column { kSample, kCloseUp, kH, kD, kV, kArea, kVolume, kFilled, kWhere, kWhen, kColumns };

 public slots:
  void Refresh();

 private:
  SampleBook* book_;
  class CacheGauge* gauge_;
  QLabel* caption_;
  QTableWidget* table_;
};

}  // namespace rover::gui
