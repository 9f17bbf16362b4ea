#include "ground_station/gui/sample_book.h"

#include <cmath>

namespace rover::gui {

SampleBook::SampleBook(QObject* parent) : QObject(parent) {}

std::vector<KnownSample> SampleBook::designated() const {
  std::vector<KnownSample> out;
  for (const auto& [id, s] : designated_) out.push_back(s);
  return out;
}

std::vector<KnownSample> SampleBook::cached() const {
  std::vector<KnownSample> out;
  for (const auto& [id, s] : cached_) out.push_back(s);
  return out;
}

std::optional<KnownSample> SampleBook::Find(quint32 id) const {
  if (auto it = designated_.find(id); it != designated_.end()) return it->second;
  if (auto it = cached_.find(id); it != cached_.end()) return it->second;
  return std::nullopt;
}

QImage SampleBook::CloseUp(quint32 id) const {
  auto it = close_ups_.find(id);
  return it == close_ups_.end() ? QImage() : it->second;
}

namespace {
// A finite world position, or none: a record from the wire may carry anything.
bool FiniteRecord(const proto::CachedSampleRecord& r) {
  return std::isfinite(r.found_world_m().x()) && std::isfinite(r.found_world_m().y()) &&
         std::isfinite(r.found_world_m().z());
}
}  // namespace

void SampleBook::OnTelemetry(const proto::Telemetry& t) {
  // Older servers (and replays of their archives) send no sample lists: keep what the acks said.
  if (!t.has_sample_cache() && t.designated_samples_size() == 0) {
    if (t.has_arm()) fill_fraction_ = t.arm().cache_fill_fraction();
    return;
  }
  designated_.clear();
  cached_.clear();
  auto fill = [&](const proto::CachedSampleRecord& r, bool cached) {
    if (r.sample_id() == 0 || !FiniteRecord(r)) return;
    KnownSample s;
    s.id = r.sample_id();
    s.cached = cached;
    s.record = r;
    if (auto m = marks_.find(s.id); m != marks_.end()) s.mark = m->second;
    if (auto i = interest_.find(s.id); i != interest_.end()) s.interest = i->second;
    (cached ? cached_ : designated_)[s.id] = s;
  };
  for (const auto& r : t.designated_samples()) fill(r, false);
  for (const auto& r : t.sample_cache().samples()) fill(r, true);
  cache_ = t.sample_cache();
  has_cache_ = t.has_sample_cache();
  fill_fraction_ = t.has_arm() ? t.arm().cache_fill_fraction()
                   : cache_.volume_m3() > 0 ? cache_.used_m3() / cache_.volume_m3()
                                            : 0.0;
  std::string shown;
  t.sample_cache().SerializeToString(&shown);
  for (const auto& r : t.designated_samples()) shown += r.SerializeAsString();
  shown += std::to_string(fill_fraction_) + "/" + std::to_string(marks_.size()) + "/" + std::to_string(close_ups_.size());
  if (shown != last_shown_) {
    last_shown_ = shown;
    emit changed();
  }
}

void SampleBook::NoteClick(quint32 client_id, quint32 sequence, quint64 frame_id, double u_px, double v_px) {
  if (sequence == 0) return;
  pending_clicks_[{client_id, sequence}] = SampleImageMark{frame_id, u_px, v_px, std::nullopt};
}

void SampleBook::OnAck(const proto::CommandAck& ack) {
  const auto key = std::make_pair(ack.client_id(), ack.sequence());
  const bool final_state = ack.state() >= proto::ACK_COMPLETED;
  bool touched = false;
  if (ack.state() == proto::ACK_COMPLETED && ack.has_segment_result()) {
    const proto::SegmentResult& r = ack.segment_result();
    for (const proto::SampleBlob& b : r.blobs()) {
      if (b.catalog_id() == 0) continue;
      SampleImageMark mark{r.frame_id(), b.u_px(), b.v_px(), std::nullopt};
      if (b.located()) mark.right_px = std::make_pair(b.right_u_px(), b.right_v_px());
      marks_[b.catalog_id()] = mark;
      interest_[b.catalog_id()] = b.interest();
      touched = true;
    }
  }
  if (ack.has_arm_result()) {
    const proto::ArmRoutineResult& r = ack.arm_result();
    if (ack.state() == proto::ACK_COMPLETED && r.routine() == "designate_sample" && r.sample_id() != 0) {
      if (auto it = pending_clicks_.find(key); it != pending_clicks_.end()) {
        marks_[r.sample_id()] = it->second;
        touched = true;
      }
    }
    if (!r.micro_image_png().empty() && r.sample_id() != 0) {
      QImage picture;
      const std::string& png = r.micro_image_png();
      if (picture.loadFromData(reinterpret_cast<const uchar*>(png.data()), static_cast<int>(png.size()), "PNG")) {
        close_ups_[r.sample_id()] = picture;
        touched = true;
      }
    }
  }
  if (final_state) pending_clicks_.erase(key);
  if (!touched) return;
  for (auto* book : {&designated_, &cached_}) {
    for (auto& [id, s] : *book) {
      if (auto m = marks_.find(id); m != marks_.end()) s.mark = m->second;
      if (auto i = interest_.find(id); i != interest_.end()) s.interest = i->second;
    }
  }
  last_shown_.clear();  // the next telemetry redraws too
  emit changed();
}

}  // namespace rover::gui
