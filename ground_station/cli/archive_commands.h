#pragma once

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace rover {

// rover_cli's `archive` commands: they read a mission archive file and never connect.
struct ArchiveCliOptions {
  bool json = false;               // one JSON object a line
  std::string format = "json";     // export: json, csv or tum
  std::string kind;                // export: only this envelope kind (telemetry, ack, event, ...)
  std::optional<double> from_s;    // export: rover time window, seconds, inclusive
  std::optional<double> to_s;
};

// words: {"archive", "list"|"export"|"commands"|"check", FILE}. Returns rover_cli's exit code:
// 0 done, 1 the archive cannot be read (the message names the file), 2 usage.
int RunArchiveCommand(const std::vector<std::string>& words, const ArchiveCliOptions& options,
                      std::ostream& out, std::ostream& err);

// For --help.
std::string ArchiveCommandHelp();

}  // namespace rover
