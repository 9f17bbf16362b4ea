#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "common/status/status.h"
#include "proto/archive.pb.h"
#include "proto/commands.pb.h"
#include "rover_server/archive/sqlite_db.h"
#include "rover_server/behaviors/persistent_state.h"
#include "rover_server/server/envelope_recorder.h"

namespace rover {

// Defaults of ArchiveOptions (1 GiB cap, 50 ms flush, 512-record batches) and their check.
proto::ArchiveOptions DefaultArchiveOptions();
Status ValidateArchiveOptions(const proto::ArchiveOptions& options);

// The mission archive as the server writes it: one SQLite file in WAL mode, a writer thread that
// commits telemetry and images in batches. Record() never waits on the disk; RecordDurable() and
// Save() commit on the caller's thread (with everything queued before them) and return after it, which WAL with synchronous=NORMAL makes survive a crash of the process (kill -9;
// sync_full also survives power loss). Images and maps are kept as blobs under a byte cap, oldest
// images pruned first, then oldest maps, never the newest of a kind. A write that fails (a full
// disk, an I/O error) stops recording for good, tells the failure sink once, and lets every
// caller go on: the rover must not stop because its archive did.
class ArchiveWriter : public EnvelopeRecorder, public PersistentStateInterface {
 public:
  struct Stats {
    std::uint64_t recorded = 0;      // envelopes committed
    std::uint64_t dropped = 0;       // telemetry or images dropped: the queue was full
    std::uint64_t commits = 0;
    std::uint64_t pruned_blobs = 0;  // images and maps whose bytes were pruned under the cap
    std::uint64_t bytes = 0;         // recorded bytes the cap counts (bodies and blobs)
    bool stopped = false;            // recording has stopped after a failed write
    std::string stop_reason;
  };
  using RoverClock = std::function<double()>;
  using FailureSink = std::function<void(const std::string& why)>;

  // Opens `path` for appending (creating it, or migrating an older schema forward). Fails, naming
  // the file, when it is not an archive, is damaged, is a newer schema, or cannot be written.
  // `options` must have passed ValidateArchiveOptions.
  static StatusOr<std::unique_ptr<ArchiveWriter>> Open(const std::string& path, const proto::ArchiveOptions& options,
                                                       const std::string& server_name);
  // Commits what is queued and closes the file.
  ~ArchiveWriter() override;

  // Rover time for every record (seconds, the rover's clock); 0 until set. Set before recording.
  void SetRoverClock(RoverClock clock) { rover_clock_ = std::move(clock); }
  // Told once, from the writer's thread, when recording stops. Set before recording.
  void SetFailureSink(FailureSink sink) {
    std::lock_guard<std::mutex> lock(mutex_);
    failure_sink_ = std::move(sink);
  }

  void Record(Direction direction, std::uint32_t client_id, const proto::Envelope& envelope) override;
  void RecordDurable(Direction direction, std::uint32_t client_id, const proto::Envelope& envelope) override;

  std::optional<std::string> Load(const std::string& key) override;
  Status Save(const std::string& key, const std::string& bytes) override;
  // Copies another archive's state table (the previous run's) into this one; how many keys came.
  StatusOr<int> ImportStateFrom(const std::string& other_path);

  // Waits until everything recorded so far is committed (or recording has stopped).
  void Flush();
  Stats stats() const;
  const std::string& path() const { return db_.path(); }

 private:
  struct Item {
    enum class Type { kEnvelope, kState } type = Type::kEnvelope;
    Direction direction = Direction::kSent;
    std::uint32_t client_id = 0;
    std::int64_t wall_us = 0;
    double rover_time_s = 0.0;
    int body_case = 0;
    std::string bytes;  // the serialized envelope, or the state's value
    std::string key;    // state only
    std::optional<proto::CommandAck> ack;
    std::uint32_t command_sequence = 0;  // a received command's sequence
  };
  using CommandKey = std::pair<std::uint32_t, std::uint32_t>;  // client, sequence
  struct OpenCommand {
    std::int64_t id = 0;
    proto::AckState state = proto::ACK_UNSPECIFIED;
  };

  ArchiveWriter(const proto::ArchiveOptions& options);
  Status Initialize(const std::string& path, const std::string& server_name);
  Status PrepareStatements();
  Item MakeItem(Direction direction, std::uint32_t client_id, const proto::Envelope& envelope) const;
  // Queues an item; its ticket, or 0 when it was not queued (stopped, or dropped when `may_drop`).
  std::uint64_t Enqueue(Item item, bool may_drop);
  bool Committed(std::uint64_t ticket) const;
  // Commits everything queued up to `ticket` (and what came after it) unless already committed.
  void CommitThrough(std::uint64_t ticket);
  // With db_mutex_ held: writes and commits the whole queue as one transaction.
  Status CommitQueued();
  void WriterLoop();
  void Checkpoint(bool force);
  Status WriteBatch(std::deque<Item>& batch);
  Status WriteEnvelope(Item& item);
  Status WriteAck(const Item& item, std::int64_t envelope_id);
  Status Prune();
  StatusOr<std::uint64_t> UsedBytes();
  void Fail(const std::string& why);

  proto::ArchiveOptions options_;
  RoverClock rover_clock_;
  FailureSink failure_sink_;

  // The connection and its statements, held by whoever commits (the writer's thread for telemetry,
  // the caller for durable records) and by Load. Taking it before the queue keeps the rows in
  // the order they were queued.
  std::timed_mutex db_mutex_;
  SqliteDb db_;
  SqliteDb checkpoint_db_;  // the writer thread's, for checkpoints only
  std::chrono::steady_clock::time_point last_checkpoint_;
  std::int64_t run_id_ = 0;
  SqliteStatement insert_envelope_, insert_blob_, set_blob_id_, insert_command_, update_command_,
      insert_command_state_, upsert_state_, select_state_;
  std::map<CommandKey, OpenCommand> open_commands_;
  std::map<CommandKey, std::int64_t> command_envelopes_;  // received, no ack yet
  std::uint64_t bytes_ = 0;   // what the cap counts; stats_.bytes after each commit
  std::uint64_t pruned_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable wake_writer_;
  std::deque<Item> queue_;
  std::uint64_t next_ticket_ = 0;       // tickets handed out
  std::uint64_t committed_ticket_ = 0;  // every ticket up to this one is on disk
  bool stopping_ = false;
  Stats stats_;
  std::thread writer_;
};

}  // namespace rover
