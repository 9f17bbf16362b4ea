#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/status/status.h"
#include "proto/envelope.pb.h"
#include "rover_server/archive/sqlite_db.h"

namespace rover {

// A mission archive opened read-only, for rover_cli, the console's replay and tests. Never
// writes, so it can read an archive the server is still recording, one left by a killed server,
// or one from a newer schema (then `note()` says so, and only the columns this build knows are read).
class ArchiveReader {
 public:
  struct KindSummary {
    std::string kind;
    std::int64_t count = 0;
    std::int64_t bytes = 0;
    std::int64_t pruned = 0;  // images and maps whose bytes the cap pruned
    double first_rover_time_s = 0.0, last_rover_time_s = 0.0;
  };
  struct Summary {
    int schema_version = 0;
    std::int64_t runs = 0;
    std::int64_t envelopes = 0;
    std::int64_t commands = 0;
    std::int64_t first_wall_us = 0, last_wall_us = 0;
    std::vector<KindSummary> kinds;
    std::vector<std::string> state_keys;
  };
  struct Filter {
    std::string kind;                 // empty: every kind
    std::optional<double> from_s;     // rover time, inclusive
    std::optional<double> to_s;
  };
  struct Row {
    std::int64_t id = 0;
    std::int64_t wall_us = 0;
    double rover_time_s = 0.0;
    bool sent = false;          // false: received by the server
    std::uint32_t client_id = 0;
    std::string kind;
    std::int64_t bytes = 0;
    bool pruned = false;        // an image or map whose bytes were pruned: `envelope` is empty
    proto::Envelope envelope;
  };
  struct CommandRow {
    std::uint32_t client_id = 0;
    std::uint32_t seq = 0;
    std::string command;
    std::string state;   // the latest state's name: COMPLETED, FAILED, ...
    std::string reason;  // REASON_...
    std::string message;
    std::int64_t first_wall_us = 0, last_wall_us = 0;
    std::vector<std::string> states;  // every state it went through, in order
  };

  // Fails with a sentence naming the file: missing, not a database, damaged, not a rover archive.
  static StatusOr<std::unique_ptr<ArchiveReader>> Open(const std::string& path);

  const std::string& path() const { return db_.path(); }
  int schema_version() const { return schema_version_; }
  // Empty, or why the archive is read with care (a newer schema).
  const std::string& note() const { return note_; }

  StatusOr<Summary> Summarize();
  // Calls `visit` for each row in order of recording until it returns false. A row whose envelope
  // no longer parses is an error naming its id.
  Status ForEach(const Filter& filter, const std::function<bool(const Row&)>& visit);
  StatusOr<std::vector<CommandRow>> Commands();
  StatusOr<std::map<std::string, std::string>> State();
  // SQLite's integrity_check: "ok", or its findings.
  StatusOr<std::string> IntegrityCheck();

 private:
  SqliteDb db_;
  int schema_version_ = 0;
  std::string note_;
};

}  // namespace rover
