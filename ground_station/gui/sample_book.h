#pragma once

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <QImage>
#include <QObject>

#include "proto/commands.pb.h"
#include "proto/telemetry.pb.h"

namespace rover::gui {

// Where a sample was seen in the stereo images: the frame and the left-image pixel it was
// designated at (a click, or a segmented blob's centroid), and its match in the right image when
// segmentation found one.
struct SampleImageMark {
  quint64 frame_id = 0;
  double u_px = 0.0, v_px = 0.0;
  std::optional<std::pair<double, double>> right_px;
};

struct KnownSample {
  quint32 id = 0;
  bool cached = false;
  // What the rover keeps of it: where in the world it was found, signature, pixel area, volume.
  proto::CachedSampleRecord record;
  std::optional<SampleImageMark> mark;
  std::optional<double> interest;  // eq. 3.27, when segmentation offered it
};

// What the console knows of the rover's samples, from the telemetry (the designated samples and
// the cache's record, thesis fig. 3.24) and the acks (where in the images each was designated,
// its interest, the micro-camera's close-ups, which the telemetry leaves out). Emits `changed`
// only when something a view shows changed, so the tables do not redraw at the telemetry's rate.
class SampleBook : public QObject {
  Q_OBJECT

 public:
  explicit SampleBook(QObject* parent = nullptr);

  // The designated samples (not yet cached), by id, then the cached ones, by id.
  std::vector<KnownSample> designated() const;
  std::vector<KnownSample> cached() const;
  std::optional<KnownSample> Find(quint32 id) const;
  const proto::SampleCacheRecord& cache() const { return cache_; }
  double cache_fill_fraction() const { return fill_fraction_; }
  bool has_cache() const { return has_cache_; }
  // The micro-camera's close-up of a sample, when an image routine on it was heard.
  QImage CloseUp(quint32 id) const;

 public slots:
  void OnTelemetry(const rover::proto::Telemetry& telemetry);
  void OnAck(const rover::proto::CommandAck& ack);
  // A designation asked by a click at (u, v) of frame `frame_id`: the ack that completes command
  // (client, sequence) gives the sample's id, this its place in the image.
  void NoteClick(quint32 client_id, quint32 sequence, quint64 frame_id, double u_px, double v_px);

 signals:
  void changed();

 private:
  std::map<quint32, KnownSample> designated_;
  std::map<quint32, KnownSample> cached_;
  std::map<quint32, SampleImageMark> marks_;
  std::map<quint32, double> interest_;
  std::map<quint32, QImage> close_ups_;
  std::map<std::pair<quint32, quint32>, SampleImageMark> pending_clicks_;
  proto::SampleCacheRecord cache_;
  double fill_fraction_ = 0.0;
  bool has_cache_ = false;
  std::string last_shown_;  // what the views show, serialised, to tell a change
};

}  // namespace rover::gui
