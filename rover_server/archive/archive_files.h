#pragma once

#include <optional>
#include <string>

#include "common/status/status.h"

namespace rover {

// Archive files in an --archive-dir: one a server run, named by its start time in UTC
// ("mission-20261218T125500Z.rover-archive", with "-2", "-3" ... when that name is taken).
inline constexpr char kArchiveExtension[] = ".rover-archive";

// Creates `dir` when missing and returns a new file's path in it, or why it cannot.
StatusOr<std::string> NewArchivePath(const std::string& dir);

// The newest archive in `dir` other than `except` (by name, which sorts by start time), if any.
std::optional<std::string> PreviousArchive(const std::string& dir, const std::string& except);

}  // namespace rover
