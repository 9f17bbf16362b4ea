#include "rover_server/archive/sqlite_db.h"

#include <sqlite3.h>

namespace rover {

SqliteDb::~SqliteDb() { Close(); }

Status SqliteDb::Open(const std::string& path, Mode mode) {
  Close();
  path_ = path;
  const int flags = mode == Mode::kReadOnly ? SQLITE_OPEN_READONLY
                                            : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  // FULLMUTEX: the writer's thread and the threads that wait on it never share a statement, but a
  // reader in a tool may be handed across threads.
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags | SQLITE_OPEN_FULLMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    Status s = Status::Error(path + ": cannot open: " +
                             (db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc)));
    Close();
    return s;
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, 2000);
  return Status::Ok();
}

void SqliteDb::Close() {
  if (db_) sqlite3_close_v2(db_);
  db_ = nullptr;
}

Status SqliteDb::Exec(const std::string& sql) {
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message);
  if (rc == SQLITE_OK) return Status::Ok();
  std::string text = message ? message : sqlite3_errstr(rc);
  sqlite3_free(message);
  return Status::Error(path_ + ": " + text);
}

StatusOr<std::int64_t> SqliteDb::QueryInt(const std::string& sql) {
  SqliteStatement statement;
  if (Status s = statement.Prepare(*this, sql); !s.ok()) return s;
  auto row = statement.Step();
  if (!row.ok()) return row.status();
  return *row ? statement.ColumnInt(0) : 0;
}

std::int64_t SqliteDb::LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }

int SqliteDb::last_error_code() const { return db_ ? sqlite3_extended_errcode(db_) : SQLITE_MISUSE; }

Status SqliteDb::Error(std::string_view what) const {
  return Status::Error(path_ + ": " + std::string(what) + ": " + (db_ ? sqlite3_errmsg(db_) : "not open"));
}

SqliteStatement::~SqliteStatement() {
  if (stmt_) sqlite3_finalize(stmt_);
}

Status SqliteStatement::Prepare(SqliteDb& db, const std::string& sql) {
  if (stmt_) sqlite3_finalize(stmt_);
  stmt_ = nullptr;
  db_ = &db;
  if (sqlite3_prepare_v2(db.handle(), sql.c_str(), static_cast<int>(sql.size()), &stmt_, nullptr) != SQLITE_OK) {
    return db.Error("cannot prepare '" + sql.substr(0, 60) + "'");
  }
  return Status::Ok();
}

void SqliteStatement::BindInt(int index, std::int64_t value) { sqlite3_bind_int64(stmt_, index, value); }
void SqliteStatement::BindDouble(int index, double value) { sqlite3_bind_double(stmt_, index, value); }
void SqliteStatement::BindText(int index, std::string_view text) {
  sqlite3_bind_text(stmt_, index, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
}
void SqliteStatement::BindBlob(int index, std::string_view bytes) {
  // A zero-length blob still binds as a blob, not NULL: an empty envelope is a real message.
  sqlite3_bind_blob64(stmt_, index, bytes.empty() ? "" : bytes.data(), bytes.size(), SQLITE_TRANSIENT);
}
void SqliteStatement::BindNull(int index) { sqlite3_bind_null(stmt_, index); }

StatusOr<bool> SqliteStatement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) {
    sqlite3_reset(stmt_);
    return false;
  }
  Status s = db_->Error("step");
  sqlite3_reset(stmt_);
  return s;
}

Status SqliteStatement::Run() {
  auto row = Step();
  if (!row.ok()) return row.status();
  if (*row) Reset();
  return Status::Ok();
}

void SqliteStatement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

std::int64_t SqliteStatement::ColumnInt(int index) const { return sqlite3_column_int64(stmt_, index); }
double SqliteStatement::ColumnDouble(int index) const { return sqlite3_column_double(stmt_, index); }
std::string SqliteStatement::ColumnText(int index) const {
  const auto* text = sqlite3_column_text(stmt_, index);
  return text ? std::string(reinterpret_cast<const char*>(text), sqlite3_column_bytes(stmt_, index)) : "";
}
std::string SqliteStatement::ColumnBlob(int index) const {
  const void* data = sqlite3_column_blob(stmt_, index);
  return data ? std::string(static_cast<const char*>(data), sqlite3_column_bytes(stmt_, index)) : "";
}
bool SqliteStatement::ColumnIsNull(int index) const { return sqlite3_column_type(stmt_, index) == SQLITE_NULL; }

}  // namespace rover
