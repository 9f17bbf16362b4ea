#include "rover_server/archive/archive_schema.h"

#include <string>
#include <vector>

namespace rover {

namespace {

// kMigrations[i] takes a file from version i to i + 1. Never edit a step once released: add one.
const std::vector<std::string>& Migrations() {
  static const std::vector<std::string> steps = {
      // 0 -> 1: the envelopes, their images and maps, and the command life cycle.
      R"sql(
        CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
        CREATE TABLE runs(
          id INTEGER PRIMARY KEY,
          started_wall_us INTEGER NOT NULL,
          server_name TEXT NOT NULL,
          note TEXT NOT NULL DEFAULT '');
        -- One row per envelope the server sent or received. direction: 0 received, 1 sent.
        -- client_id: the client it came from or went to, 0 for every client. kind: the envelope's
        -- body field (telemetry, ack, event, ...). body: the serialized Envelope, or NULL when it
        -- is an image or map kept in blobs (blob_id NULL once pruned).
        CREATE TABLE envelopes(
          id INTEGER PRIMARY KEY,
          run_id INTEGER NOT NULL,
          wall_us INTEGER NOT NULL,
          rover_time_s REAL NOT NULL,
          direction INTEGER NOT NULL,
          client_id INTEGER NOT NULL,
          kind TEXT NOT NULL,
          bytes INTEGER NOT NULL,
          body BLOB,
          blob_id INTEGER);
        -- Rows go in in time order, so the rowid is the time index; kind has its own. Every other
        -- index would be one more page for each ack's commit to write before the ack may leave.
        CREATE INDEX envelopes_by_kind ON envelopes(kind, wall_us);
        CREATE TABLE blobs(id INTEGER PRIMARY KEY, kind TEXT NOT NULL, envelope BLOB NOT NULL);
        -- One row per command (a client's sequence number from its first ack to its final one),
        -- with the state it is in now; command_states holds one row per state it went through.
        CREATE TABLE commands(
          id INTEGER PRIMARY KEY,
          run_id INTEGER NOT NULL,
          client_id INTEGER NOT NULL,
          seq INTEGER NOT NULL,
          command TEXT NOT NULL,
          command_envelope_id INTEGER,
          state TEXT NOT NULL,
          reason TEXT NOT NULL,
          message TEXT NOT NULL,
          first_wall_us INTEGER NOT NULL,
          last_wall_us INTEGER NOT NULL);
        CREATE TABLE command_states(
          id INTEGER PRIMARY KEY,
          command_id INTEGER NOT NULL,
          wall_us INTEGER NOT NULL,
          rover_time_s REAL NOT NULL,
          state TEXT NOT NULL,
          progress_pct INTEGER NOT NULL,
          reason TEXT NOT NULL,
          message TEXT NOT NULL,
          envelope_id INTEGER NOT NULL);
      )sql",
      // 1 -> 2: what survives a restart.
      R"sql(
        CREATE TABLE state(
          key TEXT PRIMARY KEY,
          value BLOB NOT NULL,
          wall_us INTEGER NOT NULL,
          run_id INTEGER NOT NULL);
      )sql",
  };
  return steps;
}

}  // namespace

StatusOr<int> ReadSchemaVersion(SqliteDb& db) {
  // The first read of the header: a file that is not a database fails here.
  auto version = db.QueryInt("PRAGMA user_version");
  if (!version.ok()) return Status::Error(version.status().message() + " (not a rover archive, or damaged)");
  auto app = db.QueryInt("PRAGMA application_id");
  if (!app.ok()) return app.status();
  auto tables = db.QueryInt("SELECT count(*) FROM sqlite_master");
  if (!tables.ok()) return Status::Error(tables.status().message() + " (damaged)");
  if (*tables == 0 && *version == 0) return 0;
  if (*app != kArchiveApplicationId) {
    return Status::Error(db.path() + ": not a rover archive (an SQLite database of another kind)");
  }
  return static_cast<int>(*version);
}

Status MigrateArchive(SqliteDb& db, int target) {
  auto version = ReadSchemaVersion(db);
  if (!version.ok()) return version.status();
  const auto& steps = Migrations();
  if (*version > static_cast<int>(steps.size())) {
    return Status::Error(db.path() + ": archive schema " + std::to_string(*version) +
                         " is newer than this build's " + std::to_string(kArchiveSchemaVersion) +
                         "; it can be read but not written");
  }
  for (int v = *version; v < target; ++v) {
    const std::string sql = "BEGIN IMMEDIATE;" + steps[v] + "PRAGMA application_id = " +
                            std::to_string(kArchiveApplicationId) + "; PRAGMA user_version = " +
                            std::to_string(v + 1) + "; COMMIT;";
    if (Status s = db.Exec(sql); !s.ok()) {
      (void)db.Exec("ROLLBACK");
      return Status::Error(s.message() + " (migrating the archive from schema " + std::to_string(v) + ")");
    }
  }
  return Status::Ok();
}

}  // namespace rover
