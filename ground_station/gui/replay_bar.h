#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <QWidget>

#include "common/status/status.h"
#include "proto/envelope.pb.h"

class QLabel;
class QPushButton;
class QSlider;
class QDoubleSpinBox;
class QTimer;

namespace rover::gui {

class LinkBridge;

// The replay's timeline: plays a mission archive's sent envelopes into the console's views through
// the LinkBridge, at the pace they were recorded times `speed`, with play/pause, a slider to seek
// and the speed. A seek shows the views as they were at that moment (the latest telemetry, images
// and maps before it); the event log and the map's track keep what was played before the seek.
class ReplayBar : public QWidget {
  Q_OBJECT

 public:
  // Reads every envelope the server sent from `path` into memory; the reason when it cannot.
  static StatusOr<std::vector<proto::Envelope>> Load(const std::string& path, std::vector<std::int64_t>* wall_us);

  ReplayBar(std::vector<proto::Envelope> envelopes, std::vector<std::int64_t> wall_us, LinkBridge* bridge,
            double speed, QWidget* parent = nullptr);

  void Play();
  void Pause();
  void SeekTo(double t_s);  // seconds from the first envelope
  double position_s() const { return position_s_; }
  std::size_t played() const { return next_; }

 private:
  void Tick();
  void PlayUntil(double t_s);
  void UpdateLabel();

  std::vector<proto::Envelope> envelopes_;
  std::vector<std::int64_t> wall_us_;
  LinkBridge* bridge_;
  double duration_s_ = 0.0;
  double position_s_ = 0.0;
  std::size_t next_ = 0;  // the first envelope not yet played
  QPushButton* play_;
  QSlider* slider_;
  QDoubleSpinBox* speed_;
  QLabel* label_;
  QTimer* timer_;
  bool slider_moving_ = false;
};

}  // namespace rover::gui
