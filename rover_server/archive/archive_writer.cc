#include "rover_server/archive/archive_writer.h"

#include <sqlite3.h>

#include <chrono>
#include <cmath>

#include "common/framing/frame_codec.h"
#include "rover_server/archive/archive_names.h"
#include "rover_server/archive/archive_schema.h"

namespace rover {

namespace {

// An ack or event that waits longer than this for its commit goes out anyway and recording
// stops: a disk that hangs must not hang the rover's command loop.
constexpr auto kDurableWaitLimit = std::chrono::seconds(10);

bool IsBlobKind(int body_case) {
  return body_case == proto::Envelope::kStereoPair || body_case == proto::Envelope::kTerrainMap ||
         body_case == proto::Envelope::kWorldMap || body_case == proto::Envelope::kSkyImage;
}

}  // namespace

proto::ArchiveOptions DefaultArchiveOptions() {
  proto::ArchiveOptions o;
  o.set_cap_bytes(1ull << 30);
  o.set_flush_period_s(0.05);
  o.set_max_batch(512);
  o.set_max_queued(20000);
  o.set_sync_full(false);
  o.set_max_file_bytes(0);
  return o;
}

Status ValidateArchiveOptions(const proto::ArchiveOptions& o) {
  if (o.cap_bytes() == 0) return Status::Error("archive.cap_bytes must be > 0");
  if (!std::isfinite(o.flush_period_s()) || o.flush_period_s() <= 0.0 || o.flush_period_s() > 10.0) {
    return Status::Error("archive.flush_period_s must be in (0, 10]");
  }
  if (o.max_batch() < 1) return Status::Error("archive.max_batch must be >= 1");
  if (o.max_queued() < 16) return Status::Error("archive.max_queued must be >= 16");
  if (o.max_file_bytes() != 0 && o.max_file_bytes() < (1u << 16)) {
    return Status::Error("archive.max_file_bytes must be 0 (none) or >= 65536");
  }
  return Status::Ok();
}

ArchiveWriter::ArchiveWriter(const proto::ArchiveOptions& options) : options_(options) {}

StatusOr<std::unique_ptr<ArchiveWriter>> ArchiveWriter::Open(const std::string& path,
                                                             const proto::ArchiveOptions& options,
                                                             const std::string& server_name) {
  std::unique_ptr<ArchiveWriter> writer(new ArchiveWriter(options));
  if (Status s = writer->Initialize(path, server_name); !s.ok()) return s;
  writer->writer_ = std::thread([w = writer.get()] { w->WriterLoop(); });
  return writer;
}

Status ArchiveWriter::Initialize(const std::string& path, const std::string& server_name) {
  if (Status s = db_.Open(path, SqliteDb::Mode::kReadWriteCreate); !s.ok()) return s;
  // A damaged file must be refused before anything is appended to it.
  auto version = ReadSchemaVersion(db_);
  if (!version.ok()) return version.status();
  if (*version > 0) {
    auto check = db_.QueryInt("SELECT count(*) FROM pragma_quick_check WHERE quick_check != 'ok'");
    if (!check.ok()) return Status::Error(check.status().message() + " (damaged)");
    if (*check != 0) return Status::Error(path + ": the archive is damaged (quick_check failed); not writing to it");
  }
  SqliteStatement wal;
  if (Status s = wal.Prepare(db_, "PRAGMA journal_mode = WAL"); !s.ok()) return s;
  auto row = wal.Step();
  if (!row.ok()) return row.status();
  if (!*row || wal.ColumnText(0) != "wal") return Status::Error(path + ": cannot switch the archive to WAL mode");
  wal.Reset();
  // Checkpoints (copying the WAL into the file, with its fsyncs) run on the writer's thread over a
  // connection of their own: left to SQLite they run inside whichever commit crosses 1000 pages,
  // and an ack would wait for the disk.
  std::string pragmas = std::string("PRAGMA synchronous = ") + (options_.sync_full() ? "FULL" : "NORMAL") +
                        "; PRAGMA journal_size_limit = 8388608; PRAGMA wal_autocheckpoint = 0;";
  if (options_.max_file_bytes() > 0) {
    pragmas += "PRAGMA max_page_count = " + std::to_string(options_.max_file_bytes() / 4096) + ";";
  }
  if (Status s = db_.Exec(pragmas); !s.ok()) return s;
  if (Status s = MigrateArchive(db_); !s.ok()) return s;
  if (Status s = PrepareStatements(); !s.ok()) return s;
  if (Status s = checkpoint_db_.Open(path, SqliteDb::Mode::kReadWriteCreate); !s.ok()) return s;
  if (Status s = checkpoint_db_.Exec("PRAGMA wal_autocheckpoint = 0"); !s.ok()) return s;

  SqliteStatement run;
  if (Status s = run.Prepare(db_, "INSERT INTO runs(started_wall_us, server_name) VALUES(?, ?)"); !s.ok()) return s;
  run.BindInt(1, static_cast<std::int64_t>(WallClockMicros()));
  run.BindText(2, server_name);
  if (Status s = run.Run(); !s.ok()) return s;
  run_id_ = db_.LastInsertRowId();
  auto bytes = db_.QueryInt(
      "SELECT (SELECT coalesce(sum(length(body)), 0) FROM envelopes) + "
      "(SELECT coalesce(sum(length(envelope)), 0) FROM blobs)");
  if (!bytes.ok()) return bytes.status();
  bytes_ = static_cast<std::uint64_t>(*bytes);
  stats_.bytes = bytes_;
  return Status::Ok();
}

Status ArchiveWriter::PrepareStatements() {
  struct {
    SqliteStatement* statement;
    const char* sql;
  } const all[] = {
      {&insert_envelope_,
       "INSERT INTO envelopes(run_id, wall_us, rover_time_s, direction, client_id, kind, bytes, body) "
       "VALUES(?, ?, ?, ?, ?, ?, ?, ?)"},
      {&insert_blob_, "INSERT INTO blobs(id, kind, envelope) VALUES(?, ?, ?)"},
      {&set_blob_id_, "UPDATE envelopes SET blob_id = ?1 WHERE id = ?1"},
      {&insert_command_,
       "INSERT INTO commands(run_id, client_id, seq, command, command_envelope_id, state, reason, message, "
       "first_wall_us, last_wall_us) VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"},
      {&update_command_, "UPDATE commands SET state = ?, reason = ?, message = ?, last_wall_us = ? WHERE id = ?"},
      {&insert_command_state_,
       "INSERT INTO command_states(command_id, wall_us, rover_time_s, state, progress_pct, reason, message, "
       "envelope_id) VALUES(?, ?, ?, ?, ?, ?, ?, ?)"},
      {&upsert_state_, "INSERT OR REPLACE INTO state(key, value, wall_us, run_id) VALUES(?, ?, ?, ?)"},
      {&select_state_, "SELECT value FROM state WHERE key = ?"},
  };
  for (const auto& one : all) {
    if (Status s = one.statement->Prepare(db_, one.sql); !s.ok()) return s;
  }
  return Status::Ok();
}

ArchiveWriter::~ArchiveWriter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_writer_.notify_all();
  if (writer_.joinable()) writer_.join();
}

ArchiveWriter::Item ArchiveWriter::MakeItem(Direction direction, std::uint32_t client_id,
                                            const proto::Envelope& envelope) const {
  Item item;
  item.direction = direction;
  item.client_id = client_id;
  item.wall_us = static_cast<std::int64_t>(WallClockMicros());
  item.rover_time_s = rover_clock_ ? rover_clock_() : 0.0;
  item.body_case = static_cast<int>(envelope.body_case());
  envelope.SerializeToString(&item.bytes);
  if (envelope.has_ack()) item.ack = envelope.ack();
  if (envelope.has_command()) item.command_sequence = envelope.command().sequence();
  return item;
}

void ArchiveWriter::Record(Direction direction, std::uint32_t client_id, const proto::Envelope& envelope) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stats_.stopped) return;
  }
  Enqueue(MakeItem(direction, client_id, envelope), /*may_drop=*/true);
}

void ArchiveWriter::RecordDurable(Direction direction, std::uint32_t client_id, const proto::Envelope& envelope) {
  CommitThrough(Enqueue(MakeItem(direction, client_id, envelope), /*may_drop=*/false));
}

std::uint64_t ArchiveWriter::Enqueue(Item item, bool may_drop) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stats_.stopped || stopping_) return 0;
  if (may_drop && queue_.size() >= options_.max_queued()) {
    ++stats_.dropped;
    return 0;
  }
  queue_.push_back(std::move(item));
  const std::uint64_t ticket = ++next_ticket_;
  if (may_drop && queue_.size() >= options_.max_batch()) wake_writer_.notify_one();
  return ticket;
}

bool ArchiveWriter::Committed(std::uint64_t ticket) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return committed_ticket_ >= ticket || stats_.stopped;
}

void ArchiveWriter::CommitThrough(std::uint64_t ticket) {
  if (ticket == 0) return;
  // The caller commits, on its own thread: handing the commit to the writer's thread and waiting
  // to be woken costs two thread switches an ack, more than the commit itself. Whoever holds the
  // connection commits everything queued so far, so callers that queue together commit together.
  if (!db_mutex_.try_lock_for(kDurableWaitLimit)) {
    Fail(db_.path() + ": no commit within " + std::to_string(kDurableWaitLimit.count()) +
         " s (the disk is not answering)");
    return;
  }
  Status written = Committed(ticket) ? Status::Ok() : CommitQueued();
  db_mutex_.unlock();
  if (!written.ok()) Fail(written.message());
}

Status ArchiveWriter::CommitQueued() {
  std::deque<Item> batch;
  std::uint64_t last_ticket;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (queue_.empty() || stats_.stopped) return Status::Ok();
    batch.swap(queue_);
    last_ticket = next_ticket_;
  }
  if (Status s = WriteBatch(batch); !s.ok()) return s;
  std::lock_guard<std::mutex> lock(mutex_);
  committed_ticket_ = last_ticket;
  ++stats_.commits;
  return Status::Ok();
}

void ArchiveWriter::Flush() {
  std::uint64_t ticket;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ticket = next_ticket_;
  }
  CommitThrough(ticket);
}

ArchiveWriter::Stats ArchiveWriter::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void ArchiveWriter::Fail(const std::string& why) {
  FailureSink sink;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stats_.stopped) return;
    stats_.stopped = true;
    stats_.stop_reason = why;
    queue_.clear();
    sink = failure_sink_;
  }
  if (sink) sink(why);
}

void ArchiveWriter::WriterLoop() {
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(options_.flush_period_s()));
  for (;;) {
    bool stopping;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_writer_.wait_for(lock, period, [&] { return stopping_ || queue_.size() >= options_.max_batch(); });
      stopping = stopping_;
      if (queue_.empty() || stats_.stopped) {
        if (stopping) return;
        Checkpoint(/*force=*/false);
        continue;
      }
    }
    Status written = Status::Ok();
    {
      std::lock_guard<std::timed_mutex> lock(db_mutex_);
      written = CommitQueued();
    }
    if (!written.ok()) Fail(written.message());
    Checkpoint(/*force=*/false);
  }
}

void ArchiveWriter::Checkpoint(bool force) {
  // PASSIVE: copies what it can without waiting for, or blocking, the commits going on meanwhile.
  const auto now = std::chrono::steady_clock::now();
  if (!force && now - last_checkpoint_ < std::chrono::seconds(1)) return;
  last_checkpoint_ = now;
  sqlite3_wal_checkpoint_v2(checkpoint_db_.handle(), nullptr, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
}

Status ArchiveWriter::WriteBatch(std::deque<Item>& batch) {
  if (Status s = db_.Exec("BEGIN"); !s.ok()) return s;
  auto fail = [&](Status s) {
    const bool full = (db_.last_error_code() & 0xff) == SQLITE_FULL;
    (void)db_.Exec("ROLLBACK");
    open_commands_.clear();  // the rolled-back rows they point at are gone
    return Status::Error(full ? db_.path() + ": the disk is full (" + s.message() + ")" : s.message());
  };
  std::uint64_t recorded = 0;
  for (Item& item : batch) {
    if (item.type == Item::Type::kState) {
      upsert_state_.BindText(1, item.key);
      upsert_state_.BindBlob(2, item.bytes);
      upsert_state_.BindInt(3, item.wall_us);
      upsert_state_.BindInt(4, run_id_);
      if (Status s = upsert_state_.Run(); !s.ok()) return fail(s);
      continue;
    }
    if (Status s = WriteEnvelope(item); !s.ok()) return fail(s);
    ++recorded;
  }
  if (Status s = db_.Exec("COMMIT"); !s.ok()) return fail(s);
  std::lock_guard<std::mutex> stats_lock(mutex_);
  stats_.recorded += recorded;
  stats_.bytes = bytes_;
  stats_.pruned_blobs = pruned_;
  return Status::Ok();
}

Status ArchiveWriter::WriteEnvelope(Item& item) {
  const bool blob = IsBlobKind(item.body_case);
  insert_envelope_.BindInt(1, run_id_);
  insert_envelope_.BindInt(2, item.wall_us);
  insert_envelope_.BindDouble(3, item.rover_time_s);
  insert_envelope_.BindInt(4, static_cast<int>(item.direction));
  insert_envelope_.BindInt(5, item.client_id);
  insert_envelope_.BindText(6, EnvelopeKindName(item.body_case));
  insert_envelope_.BindInt(7, static_cast<std::int64_t>(item.bytes.size()));
  if (blob) {
    insert_envelope_.BindNull(8);
  } else {
    insert_envelope_.BindBlob(8, item.bytes);
  }
  if (Status s = insert_envelope_.Run(); !s.ok()) return s;
  const std::int64_t id = db_.LastInsertRowId();
  if (blob) {
    insert_blob_.BindInt(1, id);
    insert_blob_.BindText(2, EnvelopeKindName(item.body_case));
    insert_blob_.BindBlob(3, item.bytes);
    if (Status s = insert_blob_.Run(); !s.ok()) return s;
    set_blob_id_.BindInt(1, id);
    if (Status s = set_blob_id_.Run(); !s.ok()) return s;
    // At once, not at the end of the batch: the file then never holds more than the cap and one
    // image.
    if (Status s = Prune(); !s.ok()) return s;
  }
  bytes_ += item.bytes.size();
  if (item.direction == Direction::kReceived && item.body_case == proto::Envelope::kCommand) {
    command_envelopes_[{item.client_id, item.command_sequence}] = id;
  }
  if (item.ack) return WriteAck(item, id);
  return Status::Ok();
}

Status ArchiveWriter::WriteAck(const Item& item, std::int64_t envelope_id) {
  const proto::CommandAck& ack = *item.ack;
  const CommandKey key{ack.client_id(), ack.sequence()};
  const std::string state = AckStateShortName(ack.state());
  const std::string reason = proto::Reason_Name(ack.reason());
  auto open = open_commands_.find(key);
  if (open == open_commands_.end()) {
    insert_command_.BindInt(1, run_id_);
    insert_command_.BindInt(2, ack.client_id());
    insert_command_.BindInt(3, ack.sequence());
    insert_command_.BindText(4, ack.command_name());
    if (auto c = command_envelopes_.find(key); c != command_envelopes_.end()) {
      insert_command_.BindInt(5, c->second);
      command_envelopes_.erase(c);
    } else {
      insert_command_.BindNull(5);  // the server's own (homing at start-up)
    }
    insert_command_.BindText(6, state);
    insert_command_.BindText(7, reason);
    insert_command_.BindText(8, ack.message());
    insert_command_.BindInt(9, item.wall_us);
    insert_command_.BindInt(10, item.wall_us);
    if (Status s = insert_command_.Run(); !s.ok()) return s;
    open = open_commands_.emplace(key, OpenCommand{db_.LastInsertRowId(), proto::ACK_UNSPECIFIED}).first;
  } else {
    update_command_.BindText(1, state);
    update_command_.BindText(2, reason);
    update_command_.BindText(3, ack.message());
    update_command_.BindInt(4, item.wall_us);
    update_command_.BindInt(5, open->second.id);
    if (Status s = update_command_.Run(); !s.ok()) return s;
  }
  // One row per state: progress within EXECUTING updates the command, not its history.
  if (open->second.state != ack.state()) {
    insert_command_state_.BindInt(1, open->second.id);
    insert_command_state_.BindInt(2, item.wall_us);
    insert_command_state_.BindDouble(3, item.rover_time_s);
    insert_command_state_.BindText(4, state);
    insert_command_state_.BindInt(5, ack.progress_pct());
    insert_command_state_.BindText(6, reason);
    insert_command_state_.BindText(7, ack.message());
    insert_command_state_.BindInt(8, envelope_id);
    if (Status s = insert_command_state_.Run(); !s.ok()) return s;
    open->second.state = ack.state();
  }
  if (IsFinalAck(ack.state())) open_commands_.erase(open);
  return Status::Ok();
}

StatusOr<std::uint64_t> ArchiveWriter::UsedBytes() {
  // Pages in use, free ones not counted: what the file would need if it were vacuumed, and what it
  // grows by once the free pages run out.
  auto pages = db_.QueryInt("PRAGMA page_count");
  auto free = db_.QueryInt("PRAGMA freelist_count");
  auto size = db_.QueryInt("PRAGMA page_size");
  for (const auto* v : {&pages, &free, &size}) {
    if (!v->ok()) return v->status();
  }
  return static_cast<std::uint64_t>((*pages - *free) * *size);
}

Status ArchiveWriter::Prune() {
  auto used = UsedBytes();
  if (!used.ok()) return used.status();
  if (*used <= options_.cap_bytes()) return Status::Ok();
  std::uint64_t over = *used - options_.cap_bytes();
  // Oldest first within each class, images before maps; the newest of each kind always stays so
  // the console has something to show.
  static const char* const kClasses[] = {"'stereo_pair', 'sky_image'", "'terrain_map', 'world_map'"};
  for (const char* kinds : kClasses) {
    SqliteStatement oldest;
    const std::string sql = std::string("SELECT id, length(envelope) FROM blobs b WHERE kind IN (") + kinds +
                            ") AND id < (SELECT max(id) FROM blobs n WHERE n.kind = b.kind) ORDER BY id LIMIT 64";
    if (Status s = oldest.Prepare(db_, sql); !s.ok()) return s;
    SqliteStatement remove, unlink;
    if (Status s = remove.Prepare(db_, "DELETE FROM blobs WHERE id = ?"); !s.ok()) return s;
    if (Status s = unlink.Prepare(db_, "UPDATE envelopes SET blob_id = NULL WHERE id = ?"); !s.ok()) return s;
    while (over > 0) {
      std::vector<std::pair<std::int64_t, std::int64_t>> victims;
      for (;;) {
        auto row = oldest.Step();
        if (!row.ok()) return row.status();
        if (!*row) break;
        victims.emplace_back(oldest.ColumnInt(0), oldest.ColumnInt(1));
      }
      if (victims.empty()) break;
      for (const auto& [id, bytes] : victims) {
        if (over == 0) break;
        remove.BindInt(1, id);
        if (Status s = remove.Run(); !s.ok()) return s;
        unlink.BindInt(1, id);
        if (Status s = unlink.Run(); !s.ok()) return s;
        bytes_ -= std::min<std::uint64_t>(bytes_, static_cast<std::uint64_t>(bytes));
        over -= std::min<std::uint64_t>(over, static_cast<std::uint64_t>(bytes));
        ++pruned_;
      }
    }
  }
  return Status::Ok();
}

std::optional<std::string> ArchiveWriter::Load(const std::string& key) {
  std::lock_guard<std::timed_mutex> lock(db_mutex_);
  select_state_.BindText(1, key);
  auto row = select_state_.Step();
  if (!row.ok() || !*row) return std::nullopt;
  std::string value = select_state_.ColumnBlob(0);
  select_state_.Reset();
  return value;
}

Status ArchiveWriter::Save(const std::string& key, const std::string& bytes) {
  Item item;
  item.type = Item::Type::kState;
  item.wall_us = static_cast<std::int64_t>(WallClockMicros());
  item.key = key;
  item.bytes = bytes;
  const std::uint64_t ticket = Enqueue(std::move(item), /*may_drop=*/false);
  if (ticket == 0) return Status::Error(path() + ": recording has stopped; the state was not saved");
  CommitThrough(ticket);
  std::lock_guard<std::mutex> lock(mutex_);
  if (committed_ticket_ < ticket) return Status::Error(path() + ": the state was not saved: " + stats_.stop_reason);
  return Status::Ok();
}

StatusOr<int> ArchiveWriter::ImportStateFrom(const std::string& other_path) {
  SqliteDb other;
  if (Status s = other.Open(other_path, SqliteDb::Mode::kReadOnly); !s.ok()) return s;
  auto version = ReadSchemaVersion(other);
  if (!version.ok()) return version.status();
  if (*version < 2) return 0;  // no state table before schema 2
  SqliteStatement rows;
  if (Status s = rows.Prepare(other, "SELECT key, value FROM state ORDER BY key"); !s.ok()) return s;
  int count = 0;
  for (;;) {
    auto row = rows.Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    if (Status s = Save(rows.ColumnText(0), rows.ColumnBlob(1)); !s.ok()) return s;
    ++count;
  }
  return count;
}

}  // namespace rover
