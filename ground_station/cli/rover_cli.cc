// rover_cli: drives rover_server from the shell and from scripts.
// Exit codes: 0 done, 1 a command failed or was rejected, 2 usage, 3 no connection, 130 interrupted.
#include <atomic>
#include <cstdint>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <mutex>
#include <thread>

#include <CLI/CLI.hpp>
#include <google/protobuf/util/json_util.h>

#include "common/geometry/pose2.h"
#include "ground_station/cli/archive_commands.h"
#include "ground_station/cli/cli_steps.h"
#include "common/net/dev_pki.h"
#include "ground_station/cli/json_text.h"
#include "ground_station/link/rover_link.h"

namespace {

using rover::JsonString;

constexpr int kExitDone = 0;
constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;
constexpr int kExitNoConnection = 3;
constexpr int kExitInterrupted = 130;

std::atomic<bool> g_interrupted{false};
std::atomic<std::uint64_t> g_telemetry_count{0};  // telemetry messages heard so far
std::mutex g_output_mutex;

void OnSignal(int) { g_interrupted = true; }

std::string ToJson(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

std::string StateName(rover::proto::AckState state) {
  std::string name = rover::proto::AckState_Name(state);
  return name.rfind("ACK_", 0) == 0 ? name.substr(4) : name;
}

std::string DescribeTelemetry(const rover::proto::Telemetry& t) {
  char text[256];
  std::snprintf(text, sizeof(text), "t=%.1fs estimate x=%.3f m y=%.3f m yaw=%.1f deg  odometer %.2f m",
                t.rover_time_s(), t.estimate().x_m(), t.estimate().y_m(),
                rover::RadToDeg(t.estimate().yaw_rad()), t.odometer_m());
  std::string out = text;
  if (t.has_ground_truth()) {
    std::snprintf(text, sizeof(text), "  truth x=%.3f y=%.3f yaw=%.1f", t.ground_truth().x_m(),
                  t.ground_truth().y_m(), rover::RadToDeg(t.ground_truth().yaw_rad()));
    out += text;
  }
  if (!t.active_command().empty()) {
    out += "  [" + t.active_command() + " " + std::to_string(t.active_progress_pct()) + "%]";
  }
  if (t.has_arm()) {
    const auto& arm = t.arm();
    std::snprintf(text, sizeof(text), "  arm %s, %s at (%.3f, %.3f, %.3f), cache %.0f%%", arm.homed() ? "homed" : "not homed",
                  arm.tool().c_str(), arm.tool_rover_m().x_m(), arm.tool_rover_m().y_m(), arm.tool_rover_m().z_m(),
                  100.0 * arm.cache_fill_fraction());
    out += text;
    if (!arm.phase().empty()) out += " (" + arm.routine() + ": " + arm.phase() + ")";
  }
  if (t.has_faults() && t.faults().active_size() > 0) {
    out += "  faults:";
    for (int kind : t.faults().active()) out += " " + rover::CliFaultName(static_cast<rover::proto::FaultKind>(kind));
  }
  return out;
}

struct CliContext {
  rover::RoverLink* link;
  bool json;
  double command_timeout_s;
  double wait_s;
  int watch_count;
  double watch_duration_s;
  std::string image_out;  // where an image command's close-up is written
};

// `seen`: the telemetry count before the step began. Telemetry that left the rover after that is
// wanted, so a status after a command shows the rover as the command left it, not a moment
// before. For the first step it is 0: the welcome's own telemetry is fresh enough.
int RunStatus(const CliContext& cli, const rover::CliStep& step, std::uint64_t seen) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(cli.wait_s);
  std::optional<rover::proto::Telemetry> telemetry;
  while (g_telemetry_count.load() <= seen && std::chrono::steady_clock::now() < deadline && !g_interrupted) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  telemetry = cli.link->latest_telemetry();
  if (!telemetry) {
    std::cerr << "rover_cli: no telemetry from the rover within " << cli.wait_s << " s\n";
    return kExitNoConnection;
  }
  const rover::proto::Welcome welcome = cli.link->welcome();
  std::lock_guard<std::mutex> lock(g_output_mutex);
  if (cli.json) {
    std::cout << "{\"step\":" << JsonString(step.text) << ",\"welcome\":" << ToJson(welcome)
              << ",\"telemetry\":" << ToJson(*telemetry) << "}\n";
  } else {
    std::cout << "rover '" << welcome.server_name() << "', this client " << welcome.client_id()
              << " (" << (welcome.role() == rover::proto::ROLE_COMMANDER ? "commander" : "observer") << ", "
              << (welcome.tls() ? "TLS as " + welcome.peer_identity() : std::string("plain TCP")) << "), "
              << telemetry->connected_clients() << " client(s) connected\n"
              << DescribeTelemetry(*telemetry) << "\n";
  }
  return kExitDone;
}

// Set before connecting (the link's handlers may not change while it runs); `watch` turns the
// printing on.
std::atomic<bool> g_watching{false};
std::atomic<int> g_printed{0};
std::atomic<int> g_print_limit{0};  // watch --count: print no more than this many (0: no limit)
// While a goto or roam runs: a line each time the navigator takes a new step.
std::atomic<bool> g_routine_progress{false};
std::int64_t g_last_progress_step = -1;  // under g_output_mutex

std::string DescribeNavigationStep(const rover::proto::NavigationStatus& n) {
  char text[200];
  if (n.has_goal()) {
    std::snprintf(text, sizeof(text), "%s step %u/%u: %.2f m to go, %d obstacle(s): ", n.routine().c_str(), n.step(),
                  n.max_steps(), n.distance_to_goal_m(), n.obstacles_size());
  } else {
    std::snprintf(text, sizeof(text), "%s step %u/%u: ", n.routine().c_str(), n.step(), n.max_steps());
  }
  return text + n.last_decision();
}

std::string DescribeAutonomyStatus(const rover::proto::AutonomyStatus& a) {
  char text[400];
  std::snprintf(text, sizeof(text),
                "\n  %s, step %u of %u, stage %s; %u sample routine(s), %u succeeded, %u acquired; %u interesting "
                "left, %u below the threshold; cache %.0f%% full; %u collision(s); cycle %.1f ms median",
                a.running() ? "running" : "not running", a.step(), a.request().max_steps(),
                rover::proto::ExecutiveStage_Name(a.stage()).c_str(), a.attempts(), a.successes(), a.acquired(),
                a.skipped_interesting(), a.left_uninteresting(), 100.0 * a.cache_fill(), a.collisions(),
                a.cycle_ms_median());
  std::string out = text;
  if (a.end_cause() != rover::proto::AUTONOMY_END_UNSPECIFIED) {
    out += "\n  ended: " + rover::proto::AutonomyEndCause_Name(a.end_cause());
    if (a.end_reason() != 0) out += " (" + rover::proto::Reason_Name(static_cast<rover::proto::Reason>(a.end_reason())) + ")";
    if (!a.end_message().empty()) out += ": " + a.end_message();
  }
  return out;
}

// A line for each new step of a running executive (its telemetry's newest step record).
void PrintAutonomyProgress(const rover::proto::Telemetry& t, bool json) {
  if (!g_routine_progress || !t.has_autonomy() || t.autonomy().recent_steps_size() == 0) return;
  const rover::proto::ExecutiveStepRecord& r = *t.autonomy().recent_steps().rbegin();
  std::lock_guard<std::mutex> lock(g_output_mutex);
  if (static_cast<std::int64_t>(r.step()) <= g_last_progress_step) return;
  g_last_progress_step = r.step();
  if (json) {
    std::cout << "{\"progress\":" << ToJson(r) << "}" << std::endl;
  } else {
    std::cout << "autonomy step " << r.step() << ": seen " << r.seen() << "; decided " << r.decided() << "; done "
              << r.done() << std::endl;
  }
}

void PrintRoutineProgress(const rover::proto::Telemetry& t, bool json) {
  if (t.autonomy().running()) return PrintAutonomyProgress(t, json);
  if (!g_routine_progress || t.navigation().routine().empty()) return;
  std::lock_guard<std::mutex> lock(g_output_mutex);
  if (static_cast<std::int64_t>(t.navigation().step()) == g_last_progress_step) return;
  g_last_progress_step = t.navigation().step();
  if (json) {
    std::cout << "{\"progress\":" << ToJson(t.navigation()) << "}" << std::endl;
  } else {
    std::cout << DescribeNavigationStep(t.navigation()) << std::endl;
  }
}

std::string DescribeNavigationResult(const rover::proto::NavigationResult& r) {
  std::string out;
  char text[200];
  if (r.routine() == "obstacle") {
    for (const auto& o : r.obstacles()) {
      std::snprintf(text, sizeof(text), "\n  obstacle %u at (%.3f, %.3f) m, radius %.3f m", o.id(), o.center().x_m(),
                    o.center().y_m(), o.radius_m());
      out += text;
    }
    return out;
  }
  std::snprintf(text, sizeof(text), "\n  %u steps (%u forward, %u turns), %.2f m driven", r.steps(), r.forwards(),
                r.turns(), r.distance_m());
  out += text;
  if (r.routine() == "goto") {
    std::snprintf(text, sizeof(text), "; estimate %.3f m from the goal (%.3f, %.3f)", r.final_error_m(), r.goal().x_m(),
                  r.goal().y_m());
    out += text;
  }
  if (r.routine() == "roam") out += "; " + std::to_string(r.oscillation_breaks()) + " oscillation break(s)";
  return out;
}

void InstallHandlers(rover::RoverLink& link, bool json) {
  auto print = [json](const std::string& json_key, const google::protobuf::Message& m, const std::string& human) {
    if (!g_watching) return;
    std::lock_guard<std::mutex> lock(g_output_mutex);
    // Checked under the lock: messages arrive on the link's thread while RunWatch polls, and
    // --count N means N lines, not N and whatever arrived before the poll noticed.
    if (g_print_limit > 0 && g_printed >= g_print_limit) return;
    if (json) {
      std::cout << "{\"" << json_key << "\":" << ToJson(m) << "}" << std::endl;
    } else {
      std::cout << human << std::endl;
    }
    ++g_printed;
  };
  link.OnTelemetry([print, json](const rover::proto::Telemetry& t) {
    ++g_telemetry_count;
    PrintRoutineProgress(t, json);
    print("telemetry", t, DescribeTelemetry(t));
  });
  link.OnEvent([print](const rover::proto::Event& e) {
    print("event", e, "event " + rover::proto::Severity_Name(e.severity()) + " [" + e.source() + "] " + e.text());
  });
  link.OnAck([print](const rover::proto::CommandAck& a) {
    print("ack", a, "ack client " + std::to_string(a.client_id()) + " " + a.command_name() + " #" +
                        std::to_string(a.sequence()) + " " + StateName(a.state()) + " " +
                        std::to_string(a.progress_pct()) + "% " + a.message());
  });
}

int RunWatch(const CliContext& cli) {
  g_printed = 0;
  g_print_limit = cli.watch_count;
  g_watching = true;
  const auto start = std::chrono::steady_clock::now();
  int code = kExitDone;
  while (!g_interrupted) {
    if (cli.watch_count > 0 && g_printed >= cli.watch_count) break;
    if (cli.watch_duration_s > 0 &&
        std::chrono::steady_clock::now() - start > std::chrono::duration<double>(cli.watch_duration_s)) {
      break;
    }
    if (cli.link->state() != rover::LinkState::kConnected) {
      std::cerr << "rover_cli: link closed: " << cli.link->state_detail() << "\n";
      code = kExitNoConnection;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  g_watching = false;
  return code;
}

int RunCommand(const CliContext& cli, const rover::CliStep& step) {
  const bool routine = step.command.has_goto_() || step.command.has_roam() || step.command.has_autonomy_start();
  {
    std::lock_guard<std::mutex> lock(g_output_mutex);
    g_last_progress_step = -1;
  }
  g_routine_progress = routine;
  struct ProgressOff {
    ~ProgressOff() { g_routine_progress = false; }
  } progress_off;
  rover::StatusOr<std::uint32_t> sequence = cli.link->Send(step.command);
  if (!sequence.ok()) {
    std::cerr << "rover_cli: " << sequence.status().message() << "\n";
    return kExitNoConnection;
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(cli.command_timeout_s);
  std::optional<rover::proto::CommandAck> ack;
  while (!ack) {
    ack = cli.link->AwaitFinal(*sequence, 0.1);
    if (ack) break;
    if (g_interrupted) {
      rover::proto::Command stop;
      stop.mutable_stop();
      (void)cli.link->Execute(stop, 2.0);
      std::cerr << "rover_cli: interrupted; stop sent to the rover\n";
      return kExitInterrupted;
    }
    if (cli.link->state() != rover::LinkState::kConnected) {
      std::cerr << "rover_cli: the link dropped during '" << step.text << "': " << cli.link->state_detail() << "\n";
      return kExitNoConnection;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      std::cerr << "rover_cli: no final acknowledgement for '" << step.text << "' within "
                << cli.command_timeout_s << " s\n";
      return kExitFailed;
    }
  }
  if (!cli.image_out.empty() && !ack->arm_result().micro_image_png().empty()) {
    std::ofstream out(cli.image_out, std::ios::binary);
    out.write(ack->arm_result().micro_image_png().data(),
              static_cast<std::streamsize>(ack->arm_result().micro_image_png().size()));
    if (!out) std::cerr << "rover_cli: cannot write " << cli.image_out << "\n";
  }
  {
    std::lock_guard<std::mutex> lock(g_output_mutex);
    if (cli.json) {
      std::cout << "{\"step\":" << JsonString(step.text) << ",\"ack\":" << ToJson(*ack) << "}" << std::endl;
    } else {
      std::cout << step.text << ": " << StateName(ack->state());
      if (ack->reason() != rover::proto::REASON_NONE) {
        std::cout << " (" << rover::proto::Reason_Name(ack->reason()) << ")";
      }
      if (!ack->message().empty()) std::cout << ": " << ack->message();
      if (ack->has_autonomy_status()) {
        std::cout << DescribeAutonomyStatus(ack->autonomy_status());
      } else if (ack->has_navigation_result()) {
        std::cout << DescribeNavigationResult(ack->navigation_result());
      }
      std::cout << std::endl;
    }
  }
  return ack->state() == rover::proto::ACK_COMPLETED ? kExitDone : kExitFailed;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rover_cli: commands the rover server from the shell and from scripts.\n"
               "Exit codes: 0 done, 1 a command failed or was rejected, 2 usage, 3 no connection, "
               "130 interrupted (a stop is sent)."};
  app.footer(rover::CliStepHelp() + "\n" + rover::ArchiveCommandHelp());
  rover::LinkOptions options;
  options.client_name = "rover_cli";
  bool observe = false;
  CliContext cli{nullptr, false, 900.0, 5.0, 0, 0.0, ""};
  std::vector<std::string> words;
  app.add_option("--host", options.host, "rover server host")->capture_default_str();
  app.add_option("--port", options.port, "rover server port")->capture_default_str();
  app.add_flag("--json", cli.json, "print one JSON object a line instead of text");
  app.add_option("--timeout", cli.command_timeout_s, "seconds to wait for each command's final ack")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--connect-timeout", options.connect_timeout_s, "seconds to wait for the connection")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--observe", observe,
               "connect without asking for command authority (with the development PKI: as its observer)");
  rover::TlsFiles tls_flags;
  bool plain_tcp = false;
  app.add_option("--ca", tls_flags.ca_file, "CA the server's certificate must chain to (PEM)");
  app.add_option("--cert", tls_flags.cert_file, "this client's certificate (PEM); the server takes the role from it");
  app.add_option("--key", tls_flags.key_file, "this client's private key (PEM)");
  app.add_flag("--plain-tcp", plain_tcp, "no TLS: for a server configured with server.tls.plain_tcp on loopback");
  app.add_option("--count", cli.watch_count, "watch: stop after this many messages")->check(CLI::NonNegativeNumber);
  app.add_option("--duration", cli.watch_duration_s, "watch: stop after this many seconds")
      ->check(CLI::NonNegativeNumber);
  std::string tolerance, roam_steps, planner, max_steps;
  app.add_option("--tolerance", tolerance, "goto: arrive within this many metres of the goal (default 0.3)");
  app.add_option("--planner", planner, "goto: thesis or improved (default: the server's, improved)");
  app.add_option("--max-steps", max_steps, "goto: give up after this many steps (default 400)");
  app.add_option("--steps", roam_steps, "roam, autonomy start: how many steps");
  std::string goal, acquire, interest_threshold, beta, time_s;
  app.add_option("--goal", goal, "autonomy start: go to the yard point X,Y instead of roaming");
  app.add_option("--acquire", acquire, "autonomy start: the sample module, off|acquire|image|abrade|deploy");
  app.add_option("--interest-threshold", interest_threshold, "autonomy start: run the module at or above this interest");
  app.add_option("--beta", beta, "autonomy start: the interest's fall-off with the cache's fill (eq. 3.27)");
  app.add_option("--time", time_s, "autonomy start: stop after this many seconds of rover time");
  app.add_option("--image-out", cli.image_out, "image: write the micro-camera's close-up (PNG) to this file");
  rover::ArchiveCliOptions archive;
  app.add_option("--format", archive.format, "archive export: json, csv or tum")->capture_default_str();
  app.add_option("--kind", archive.kind, "archive export: only envelopes of this kind (telemetry, ack, event, ...)");
  double from_s = 0.0, to_s = 0.0;
  auto* from_opt = app.add_option("--from", from_s, "archive export: from this rover time (s)");
  auto* to_opt = app.add_option("--to", to_s, "archive export: to this rover time (s)");
  bool clear_fault = false;
  app.add_flag("--clear", clear_fault, "sim fault: clear the fault instead of injecting it");
  app.add_option("command", words, "the command and its arguments (see Commands below)")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitDone : kExitUsage;
  }
  if (clear_fault) words.push_back("--clear");
  if (words[0] == "archive") {
    archive.json = cli.json;
    if (from_opt->count() > 0) archive.from_s = from_s;
    if (to_opt->count() > 0) archive.to_s = to_s;
    return rover::RunArchiveCommand(words, archive, std::cout, std::cerr);
  }
  options.request_authority = !observe;
  cli.wait_s = options.connect_timeout_s;
  // The routines' options belong to the command's words (a script line carries them the same way).
  for (const auto& [flag, value] : {std::pair{"--tolerance", &tolerance}, std::pair{"--planner", &planner},
                                    std::pair{"--max-steps", &max_steps}, std::pair{"--steps", &roam_steps},
                                    std::pair{"--goal", &goal}, std::pair{"--acquire", &acquire},
                                    std::pair{"--interest-threshold", &interest_threshold}, std::pair{"--beta", &beta},
                                    std::pair{"--time", &time_s}}) {
    if (value->empty()) continue;
    words.push_back(flag);
    words.push_back(*value);
  }

  std::vector<rover::CliStep> steps;
  if (words[0] == "script") {
    if (words.size() != 2) {
      std::cerr << "rover_cli: usage: script FILE\n";
      return kExitUsage;
    }
    auto parsed = rover::ParseCliScript(words[1]);
    if (!parsed.ok()) {
      std::cerr << "rover_cli: " << parsed.status().message() << "\n";
      return kExitUsage;
    }
    steps = std::move(parsed).value();
  } else {
    auto parsed = rover::ParseCliStep(words);
    if (!parsed.ok()) {
      std::cerr << "rover_cli: " << parsed.status().message() << "\n";
      return kExitUsage;
    }
    steps.push_back(std::move(parsed).value());
  }

  if (!plain_tcp) {
    auto files = rover::ResolveTlsFiles(tls_flags, observe ? "observer" : "commander", std::cerr);
    if (!files.ok()) {
      std::cerr << "rover_cli: " << files.status().message() << "\n";
      return kExitUsage;
    }
    options.tls = *files;
  } else if (!tls_flags.empty()) {
    std::cerr << "rover_cli: --plain-tcp and --ca/--cert/--key exclude each other\n";
    return kExitUsage;
  }
  rover::RoverLink link(options);
  cli.link = &link;
  InstallHandlers(link, cli.json);
  if (rover::Status s = link.Connect(); !s.ok()) {
    std::cerr << "rover_cli: cannot reach the rover at " << options.host << ":" << options.port
              << ": " << s.message() << "\n";
    return kExitNoConnection;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  bool first = true;
  for (const rover::CliStep& step : steps) {
    int code = kExitDone;
    const std::uint64_t seen = first ? 0 : g_telemetry_count.load();
    first = false;
    switch (step.kind) {
      case rover::CliStep::Kind::kStatus: code = RunStatus(cli, step, seen); break;
      case rover::CliStep::Kind::kWatch: code = RunWatch(cli); break;
      case rover::CliStep::Kind::kCommand: code = RunCommand(cli, step); break;
    }
    if (code != kExitDone) {
      if (steps.size() > 1) std::cerr << "rover_cli: script stopped at '" << step.text << "'\n";
      return code;
    }
    if (g_interrupted) return kExitInterrupted;
  }
  return kExitDone;
}
