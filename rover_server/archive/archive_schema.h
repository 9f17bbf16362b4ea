#pragma once

#include <cstdint>

#include "common/status/status.h"
#include "rover_server/archive/sqlite_db.h"

namespace rover {

// The archive's schema version, in SQLite's user_version. A file at a lower version is migrated
// forward step by step when the server opens it for writing; a file at a higher one (a newer
// server's) is only read, never written.
inline constexpr int kArchiveSchemaVersion = 2;
// SQLite's application_id for rover archives ("ROVR"): tells an archive from any other database.
inline constexpr std::int32_t kArchiveApplicationId = 0x524F5652;

// The schema version in the file (0 for an empty database), or why it cannot be read: not a
// database, truncated, or another application's database.
StatusOr<int> ReadSchemaVersion(SqliteDb& db);

// Migrates an empty database or an older archive to `target` (kArchiveSchemaVersion unless a test
// builds an old file), each step in its own transaction.
Status MigrateArchive(SqliteDb& db, int target = kArchiveSchemaVersion);

}  // namespace rover
