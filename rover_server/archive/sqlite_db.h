#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "common/status/status.h"

struct sqlite3;
struct sqlite3_stmt;

namespace rover {

// A thin owner of one SQLite connection and its prepared statements. Errors come back as Status
// with SQLite's own sentence and the file's path, so every message names the archive it is about.
class SqliteDb {
 public:
  enum class Mode { kReadOnly, kReadWriteCreate };

  SqliteDb() = default;
  ~SqliteDb();
  SqliteDb(const SqliteDb&) = delete;
  SqliteDb& operator=(const SqliteDb&) = delete;

  Status Open(const std::string& path, Mode mode);
  void Close();
  bool is_open() const { return db_ != nullptr; }
  const std::string& path() const { return path_; }
  sqlite3* handle() const { return db_; }

  // Runs one or more statements that return no rows.
  Status Exec(const std::string& sql);
  // The first column of the first row of `sql` as an integer (0 when no row).
  StatusOr<std::int64_t> QueryInt(const std::string& sql);
  std::int64_t LastInsertRowId() const;
  // The extended result code of the last failure: tells SQLITE_FULL apart from the rest.
  int last_error_code() const;
  // "FILE: what SQLite said (code)".
  Status Error(std::string_view what) const;

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

// One prepared statement, reset for reuse after each Step() that finished.
class SqliteStatement {
 public:
  SqliteStatement() = default;
  ~SqliteStatement();
  SqliteStatement(const SqliteStatement&) = delete;
  SqliteStatement& operator=(const SqliteStatement&) = delete;

  Status Prepare(SqliteDb& db, const std::string& sql);
  bool prepared() const { return stmt_ != nullptr; }

  // Parameters count from 1, as in SQLite.
  void BindInt(int index, std::int64_t value);
  void BindDouble(int index, double value);
  void BindText(int index, std::string_view text);
  void BindBlob(int index, std::string_view bytes);
  void BindNull(int index);

  // One step: true while a row is ready, false once done; an error otherwise.
  StatusOr<bool> Step();
  // Runs a statement that returns no rows and resets it.
  Status Run();
  void Reset();

  std::int64_t ColumnInt(int index) const;
  double ColumnDouble(int index) const;
  std::string ColumnText(int index) const;
  std::string ColumnBlob(int index) const;
  bool ColumnIsNull(int index) const;

 private:
  SqliteDb* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
};

}  // namespace rover
