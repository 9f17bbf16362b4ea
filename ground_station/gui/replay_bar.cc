#include "ground_station/gui/replay_bar.h"

#include <algorithm>

#include <QDoubleSpinBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QSlider>
#include <QTimer>

#include "ground_station/gui/link_bridge.h"
#include "rover_server/archive/archive_reader.h"

namespace rover::gui {

namespace {
constexpr int kTickMs = 40;
constexpr int kSliderSteps = 1000;
}  // namespace

StatusOr<std::vector<proto::Envelope>> ReplayBar::Load(const std::string& path, std::vector<std::int64_t>* wall_us) {
  auto reader = ArchiveReader::Open(path);
  if (!reader.ok()) return reader.status();
  std::vector<proto::Envelope> out;
  wall_us->clear();
  Status s = (*reader)->ForEach({}, [&](const ArchiveReader::Row& row) {
    // What the console would have heard: the server's messages, not the clients'.
    if (row.sent && !row.pruned && !row.envelope.has_heartbeat()) {
      out.push_back(row.envelope);
      wall_us->push_back(row.wall_us);
    }
    return true;
  });
  if (!s.ok()) return s;
  if (out.empty()) return Status::Error(path + ": the archive holds nothing to replay");
  return out;
}

ReplayBar::ReplayBar(std::vector<proto::Envelope> envelopes, std::vector<std::int64_t> wall_us, LinkBridge* bridge,
                     double speed, QWidget* parent)
    : QWidget(parent), envelopes_(std::move(envelopes)), wall_us_(std::move(wall_us)), bridge_(bridge) {
  duration_s_ = (wall_us_.back() - wall_us_.front()) * 1e-6;
  play_ = new QPushButton("Play");
  slider_ = new QSlider(Qt::Horizontal);
  slider_->setRange(0, kSliderSteps);
  speed_ = new QDoubleSpinBox;
  speed_->setRange(0.1, 1000.0);
  speed_->setDecimals(1);
  speed_->setSuffix(" x");
  speed_->setValue(speed);
  label_ = new QLabel;
  auto* layout = new QHBoxLayout(this);
  layout->setContentsMargins(6, 2, 6, 2);
  layout->addWidget(new QLabel("Replay"));
  layout->addWidget(play_);
  layout->addWidget(slider_, 1);
  layout->addWidget(label_);
  layout->addWidget(new QLabel("speed"));
  layout->addWidget(speed_);
  timer_ = new QTimer(this);
  timer_->setInterval(kTickMs);
  connect(timer_, &QTimer::timeout, this, [this] { Tick(); });
  connect(play_, &QPushButton::clicked, this, [this] { timer_->isActive() ? Pause() : Play(); });
  connect(slider_, &QSlider::sliderPressed, this, [this] { slider_moving_ = true; });
  connect(slider_, &QSlider::sliderReleased, this, [this] {
    slider_moving_ = false;
    SeekTo(duration_s_ * slider_->value() / kSliderSteps);
  });
  UpdateLabel();
}

void ReplayBar::Play() {
  timer_->start();
  play_->setText("Pause");
}

void ReplayBar::Pause() {
  timer_->stop();
  play_->setText("Play");
}

void ReplayBar::Tick() {
  PlayUntil(std::min(duration_s_, position_s_ + speed_->value() * kTickMs * 1e-3));
  if (next_ >= envelopes_.size()) Pause();
}

void ReplayBar::PlayUntil(double t_s) {
  // The end plays everything: seconds back to microseconds may round below the last stamp.
  const std::int64_t until_us =
      t_s >= duration_s_ ? wall_us_.back() : wall_us_.front() + static_cast<std::int64_t>(t_s * 1e6);
  while (next_ < envelopes_.size() && wall_us_[next_] <= until_us) bridge_->Inject(envelopes_[next_++]);
  position_s_ = t_s;
  UpdateLabel();
}

void ReplayBar::SeekTo(double t_s) {
  t_s = std::clamp(t_s, 0.0, duration_s_);
  const std::int64_t until_us = wall_us_.front() + static_cast<std::int64_t>(t_s * 1e6);
  if (t_s >= position_s_) {
    PlayUntil(t_s);
    return;
  }
  // Backwards: the newest telemetry, images and maps before the target, so each view shows that
  // moment; events and acks are not played again.
  next_ = static_cast<std::size_t>(std::upper_bound(wall_us_.begin(), wall_us_.end(), until_us) - wall_us_.begin());
  std::vector<int> shown;
  for (std::size_t i = next_; i-- > 0;) {
    const int kind = envelopes_[i].body_case();
    if (kind == proto::Envelope::kEvent || kind == proto::Envelope::kAck) continue;
    if (std::find(shown.begin(), shown.end(), kind) != shown.end()) continue;
    shown.push_back(kind);
    bridge_->Inject(envelopes_[i]);
  }
  position_s_ = t_s;
  UpdateLabel();
}

void ReplayBar::UpdateLabel() {
  if (!slider_moving_ && duration_s_ > 0.0) {
    slider_->setValue(static_cast<int>(kSliderSteps * position_s_ / duration_s_));
  }
  label_->setText(QString("%1 / %2 s   %3 of %4 messages")
                      .arg(position_s_, 0, 'f', 1)
                      .arg(duration_s_, 0, 'f', 1)
                      .arg(next_)
                      .arg(envelopes_.size()));
}

}  // namespace rover::gui
