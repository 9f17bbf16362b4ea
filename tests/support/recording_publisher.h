#pragma once

#include <mutex>
#include <string>
#include <vector>

#include "proto/envelope.pb.h"
#include "rover_server/behaviors/publisher.h"
#include "rover_server/sim/sim_drive.h"

namespace rover::testing {

// Keeps the events a behavior publishes, for tests of what the operators were told and when:
// with `drive`, the drive motions made before each event; with `only_source`, that source's
// events alone. Thread-safe to publish into; read `events` once the behavior has returned.
class RecordingPublisher : public PublisherInterface {
 public:
  explicit RecordingPublisher(const SimDrive* drive = nullptr, std::string only_source = "")
      : drive_(drive), only_source_(std::move(only_source)) {}
  void PublishData(const proto::Envelope&) override {}
  void PublishEvent(proto::Severity severity, const std::string& source, const std::string& text) override {
    if (!only_source_.empty() && source != only_source_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    events.push_back({severity, source, text, drive_ ? drive_->stats().moves : 0});
  }
  struct Seen {
    proto::Severity severity;
    std::string source, text;
    int moves_before = 0;  // drive motions made when it was published (with a drive)
  };
  std::vector<Seen> events;

 private:
  const SimDrive* drive_;
  const std::string only_source_;
  std::mutex mutex_;
};

}  // namespace rover::testing
