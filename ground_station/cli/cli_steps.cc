#include "ground_station/cli/cli_steps.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace rover {
namespace {

std::string Join(const std::vector<std::string>& words) {
  std::string out;
  for (const auto& w : words) out += (out.empty() ? "" : " ") + w;
  return out;
}

StatusOr<double> ParseNumber(const std::string& word, const char* what) {
  errno = 0;
  char* end = nullptr;
  const double value = std::strtod(word.c_str(), &end);
  if (word.empty() || end != word.c_str() + word.size() || errno == ERANGE || !std::isfinite(value)) {
    return Status::Error(std::string("expected a number for ") + what + ", got '" + word + "'");
  }
  return value;
}

}  // namespace

std::string CliStepHelp() {
  return "Commands:\n"
         "  status                 print the rover's state and exit\n"
         "  drive forward M        drive M metres forward (negative: backward), in 0.2 m steps\n"
         "  drive backward M       drive M metres backward\n"
         "  rotate DEG             turn in place, counter-clockwise positive, in 10 deg steps\n"
         "  stop                   stop the rover and cancel every queued command (any client)\n"
         "  look                   take a stereo pair and build its terrain map (published to consoles)\n"
         "  take-authority         take command authority from whoever holds it\n"
         "  release-authority      give command authority up\n"
         "  watch                  print telemetry, events and acks until Ctrl-C (or --count)\n"
         "  script FILE            run FILE: one command a line, '#' comments, stop at first failure\n";
}

StatusOr<CliStep> ParseCliStep(const std::vector<std::string>& words) {
  if (words.empty()) return Status::Error("no command given");
  CliStep step;
  step.text = Join(words);
  const std::string& verb = words[0];
  auto want = [&](std::size_t n, const char* usage) -> Status {
    if (words.size() != n) return Status::Error("usage: " + std::string(usage));
    return Status::Ok();
  };
  if (verb == "status") {
    if (auto s = want(1, "status"); !s.ok()) return s;
    step.kind = CliStep::Kind::kStatus;
    return step;
  }
  if (verb == "watch") {
    if (auto s = want(1, "watch"); !s.ok()) return s;
    step.kind = CliStep::Kind::kWatch;
    return step;
  }
  step.kind = CliStep::Kind::kCommand;
  if (verb == "drive") {
    if (auto s = want(3, "drive forward|backward METRES"); !s.ok()) return s;
    if (words[1] != "forward" && words[1] != "backward") {
      return Status::Error("usage: drive forward|backward METRES (got '" + words[1] + "')");
    }
    StatusOr<double> metres = ParseNumber(words[2], "METRES");
    if (!metres.ok()) return metres.status();
    step.command.mutable_drive_forward()->set_distance_m(words[1] == "forward" ? *metres : -*metres);
    return step;
  }
  if (verb == "rotate") {
    if (auto s = want(2, "rotate DEGREES"); !s.ok()) return s;
    StatusOr<double> degrees = ParseNumber(words[1], "DEGREES");
    if (!degrees.ok()) return degrees.status();
    step.command.mutable_rotate()->set_angle_deg(*degrees);
    return step;
  }
  if (verb == "stop") {
    if (auto s = want(1, "stop"); !s.ok()) return s;
    step.command.mutable_stop();
    return step;
  }
  if (verb == "look") {
    if (auto s = want(1, "look"); !s.ok()) return s;
    step.command.mutable_look();
    return step;
  }
  if (verb == "take-authority") {
    if (auto s = want(1, "take-authority"); !s.ok()) return s;
    step.command.mutable_take_authority()->set_force(true);
    return step;
  }
  if (verb == "release-authority") {
    if (auto s = want(1, "release-authority"); !s.ok()) return s;
    step.command.mutable_release_authority();
    return step;
  }
  return Status::Error("unknown command '" + verb + "' (try --help)");
}

StatusOr<std::vector<CliStep>> ParseCliScript(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open the script");
  std::vector<CliStep> steps;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream tokens(line);
    std::vector<std::string> words;
    for (std::string w; tokens >> w;) words.push_back(w);
    if (words.empty()) continue;
    const std::string where = path + ":" + std::to_string(number) + ": ";
    if (words[0] == "watch" || words[0] == "script") {
      return Status::Error(where + "'" + words[0] + "' cannot run inside a script");
    }
    StatusOr<CliStep> step = ParseCliStep(words);
    if (!step.ok()) return Status::Error(where + step.status().message());
    steps.push_back(std::move(step).value());
  }
  if (steps.empty()) return Status::Error(path + ": the script has no commands");
  return steps;
}

}  // namespace rover
