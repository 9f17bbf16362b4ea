#pragma once

#include <string>
#include <vector>

#include "common/status/status.h"
#include "proto/commands.pb.h"

namespace rover {

// One thing rover_cli does: on the command line it is the positional words, in a script one line.
struct CliStep {
  enum class Kind { kStatus, kCommand, kWatch };
  Kind kind = Kind::kStatus;
  proto::Command command;  // for kCommand
  std::string text;        // the words as written, for messages
};

// A fault's name as rover_cli spells it ("stuck-wheel", ...).
std::string CliFaultName(proto::FaultKind kind);

// The commands rover_cli understands, for --help.
std::string CliStepHelp();

// Parses words such as {"drive", "forward", "0.2"}. Errors say what was expected.
StatusOr<CliStep> ParseCliStep(const std::vector<std::string>& words);

// Parses a script: one step a line, '#' starts a comment, blank lines are skipped. The whole file
// is checked before anything runs; errors name the file and line. `watch` and `script` are not
// allowed inside scripts.
StatusOr<std::vector<CliStep>> ParseCliScript(const std::string& path);

}  // namespace rover
