#include "rover_server/archive/archive_reader.h"

#include <filesystem>

#include "rover_server/archive/archive_schema.h"

namespace rover {

StatusOr<std::unique_ptr<ArchiveReader>> ArchiveReader::Open(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return Status::Error(path + ": no such archive file");
  }
  std::unique_ptr<ArchiveReader> reader(new ArchiveReader());
  if (Status s = reader->db_.Open(path, SqliteDb::Mode::kReadOnly); !s.ok()) return s;
  auto version = ReadSchemaVersion(reader->db_);
  if (!version.ok()) return version.status();
  if (*version == 0) return Status::Error(path + ": not a rover archive (an empty database)");
  reader->schema_version_ = *version;
  if (*version > kArchiveSchemaVersion) {
    reader->note_ = path + ": archive schema " + std::to_string(*version) + " is newer than this build's " +
                    std::to_string(kArchiveSchemaVersion) + "; reading the columns this build knows";
  }
  // A truncated file opens; its first read of the tables fails. Find that now, not mid-export.
  if (auto n = reader->db_.QueryInt("SELECT count(*) FROM envelopes"); !n.ok()) {
    return Status::Error(n.status().message() + " (the archive is damaged or truncated)");
  }
  return reader;
}

StatusOr<ArchiveReader::Summary> ArchiveReader::Summarize() {
  Summary summary;
  summary.schema_version = schema_version_;
  auto runs = db_.QueryInt("SELECT count(*) FROM runs");
  auto envelopes = db_.QueryInt("SELECT count(*) FROM envelopes");
  auto commands = db_.QueryInt("SELECT count(*) FROM commands");
  auto first = db_.QueryInt("SELECT coalesce(min(wall_us), 0) FROM envelopes");
  auto last = db_.QueryInt("SELECT coalesce(max(wall_us), 0) FROM envelopes");
  for (const auto* v : {&runs, &envelopes, &commands, &first, &last}) {
    if (!v->ok()) return v->status();
  }
  summary.runs = *runs;
  summary.envelopes = *envelopes;
  summary.commands = *commands;
  summary.first_wall_us = *first;
  summary.last_wall_us = *last;
  SqliteStatement kinds;
  if (Status s = kinds.Prepare(db_,
                               "SELECT kind, count(*), sum(bytes), sum(body IS NULL AND blob_id IS NULL), "
                               "min(rover_time_s), max(rover_time_s) FROM envelopes GROUP BY kind ORDER BY kind");
      !s.ok()) {
    return s;
  }
  for (;;) {
    auto row = kinds.Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    summary.kinds.push_back({kinds.ColumnText(0), kinds.ColumnInt(1), kinds.ColumnInt(2), kinds.ColumnInt(3),
                             kinds.ColumnDouble(4), kinds.ColumnDouble(5)});
  }
  if (schema_version_ >= 2) {
    auto state = State();
    if (!state.ok()) return state.status();
    for (const auto& [key, value] : *state) summary.state_keys.push_back(key);
  }
  return summary;
}

Status ArchiveReader::ForEach(const Filter& filter, const std::function<bool(const Row&)>& visit) {
  std::string sql =
      "SELECT e.id, e.wall_us, e.rover_time_s, e.direction, e.client_id, e.kind, e.bytes, "
      "coalesce(e.body, b.envelope), e.body IS NULL AND b.envelope IS NULL "
      "FROM envelopes e LEFT JOIN blobs b ON b.id = e.blob_id WHERE 1";
  if (!filter.kind.empty()) sql += " AND e.kind = ?1";
  if (filter.from_s) sql += " AND e.rover_time_s >= ?2";
  if (filter.to_s) sql += " AND e.rover_time_s <= ?3";
  sql += " ORDER BY e.id";
  SqliteStatement rows;
  if (Status s = rows.Prepare(db_, sql); !s.ok()) return s;
  if (!filter.kind.empty()) rows.BindText(1, filter.kind);
  if (filter.from_s) rows.BindDouble(2, *filter.from_s);
  if (filter.to_s) rows.BindDouble(3, *filter.to_s);
  Row row;
  for (;;) {
    auto more = rows.Step();
    if (!more.ok()) return more.status();
    if (!*more) return Status::Ok();
    row.id = rows.ColumnInt(0);
    row.wall_us = rows.ColumnInt(1);
    row.rover_time_s = rows.ColumnDouble(2);
    row.sent = rows.ColumnInt(3) == 1;
    row.client_id = static_cast<std::uint32_t>(rows.ColumnInt(4));
    row.kind = rows.ColumnText(5);
    row.bytes = rows.ColumnInt(6);
    row.pruned = rows.ColumnInt(8) != 0;
    row.envelope.Clear();
    if (!row.pruned && !row.envelope.ParseFromString(rows.ColumnBlob(7))) {
      rows.Reset();
      return Status::Error(path() + ": envelope " + std::to_string(row.id) + " does not parse (damaged)");
    }
    if (!visit(row)) {
      rows.Reset();
      return Status::Ok();
    }
  }
}

StatusOr<std::vector<ArchiveReader::CommandRow>> ArchiveReader::Commands() {
  SqliteStatement rows;
  if (Status s = rows.Prepare(db_,
                              "SELECT id, client_id, seq, command, state, reason, message, first_wall_us, last_wall_us "
                              "FROM commands ORDER BY id");
      !s.ok()) {
    return s;
  }
  std::vector<CommandRow> out;
  std::map<std::int64_t, std::size_t> index;  // commands.id -> out
  for (;;) {
    auto more = rows.Step();
    if (!more.ok()) return more.status();
    if (!*more) break;
    CommandRow c;
    c.client_id = static_cast<std::uint32_t>(rows.ColumnInt(1));
    c.seq = static_cast<std::uint32_t>(rows.ColumnInt(2));
    c.command = rows.ColumnText(3);
    c.state = rows.ColumnText(4);
    c.reason = rows.ColumnText(5);
    c.message = rows.ColumnText(6);
    c.first_wall_us = rows.ColumnInt(7);
    c.last_wall_us = rows.ColumnInt(8);
    index[rows.ColumnInt(0)] = out.size();
    out.push_back(std::move(c));
  }
  // One pass over the states in the order they were recorded (no index on command_id: the writer
  // keeps its commits small).
  SqliteStatement states;
  if (Status s = states.Prepare(db_, "SELECT command_id, state FROM command_states ORDER BY id"); !s.ok()) return s;
  for (;;) {
    auto more = states.Step();
    if (!more.ok()) return more.status();
    if (!*more) break;
    if (auto it = index.find(states.ColumnInt(0)); it != index.end()) {
      out[it->second].states.push_back(states.ColumnText(1));
    }
  }
  return out;
}

StatusOr<std::map<std::string, std::string>> ArchiveReader::State() {
  std::map<std::string, std::string> out;
  if (schema_version_ < 2) return out;
  SqliteStatement rows;
  if (Status s = rows.Prepare(db_, "SELECT key, value FROM state ORDER BY key"); !s.ok()) return s;
  for (;;) {
    auto more = rows.Step();
    if (!more.ok()) return more.status();
    if (!*more) break;
    out[rows.ColumnText(0)] = rows.ColumnBlob(1);
  }
  return out;
}

StatusOr<std::string> ArchiveReader::IntegrityCheck() {
  SqliteStatement rows;
  if (Status s = rows.Prepare(db_, "PRAGMA integrity_check"); !s.ok()) return s;
  std::string out;
  for (;;) {
    auto more = rows.Step();
    if (!more.ok()) return more.status();
    if (!*more) break;
    if (!out.empty()) out += "; ";
    out += rows.ColumnText(0);
  }
  return out;
}

}  // namespace rover
