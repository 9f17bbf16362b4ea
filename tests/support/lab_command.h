#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace rover::testing {

// Parses `args` (the subcommand path first, as typed after `rover_lab`) with `app`, whose
// subcommands the caller has added, and returns the exit code rover_lab's main would: 0, the
// command's own code (a CLI::RuntimeError it threw), or 2 for a usage error (CLI11's own codes
// are not rover_lab's).
inline int RunLabCommand(CLI::App& app, std::vector<std::string> args) {
  std::reverse(args.begin(), args.end());  // CLI11 parses a reversed vector
  try {
    app.parse(args);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    return e.get_exit_code() == 0 ? 0 : 2;
  }
  return 0;
}

}  // namespace rover::testing
