#include "ground_station/cli/archive_commands.h"

#include <cmath>
#include <cstdio>
#include <ostream>

#include <google/protobuf/util/json_util.h>

#include "ground_station/cli/json_text.h"
#include "rover_server/archive/archive_names.h"
#include "rover_server/archive/archive_reader.h"

namespace rover {

namespace {

constexpr int kDone = 0;
constexpr int kFailed = 1;
constexpr int kUsage = 2;

std::string Json(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
}

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6f", v);
  return buf;
}

// A line a person reads in CSV: what the envelope said, briefly.
std::string Summary(const ArchiveReader::Row& row) {
  if (row.pruned) return "(bytes pruned under the archive's cap)";
  const proto::Envelope& e = row.envelope;
  char buf[256];
  switch (e.body_case()) {
    case proto::Envelope::kTelemetry:
      std::snprintf(buf, sizeof(buf), "x=%.3f y=%.3f yaw=%.4f %s", e.telemetry().estimate().x_m(),
                    e.telemetry().estimate().y_m(), e.telemetry().estimate().yaw_rad(),
                    e.telemetry().active_command().c_str());
      return buf;
    case proto::Envelope::kAck:
      return e.ack().command_name() + " #" + std::to_string(e.ack().sequence()) + " " +
             AckStateShortName(e.ack().state()) + " " + std::to_string(e.ack().progress_pct()) + "% " +
             e.ack().message();
    case proto::Envelope::kEvent:
      return proto::Severity_Name(e.event().severity()) + " [" + e.event().source() + "] " + e.event().text();
    case proto::Envelope::kCommand:
      return "#" + std::to_string(e.command().sequence()) + " " +
             e.command().GetDescriptor()->FindFieldByNumber(e.command().kind_case())->name();
    default:
      return "";
  }
}

int List(ArchiveReader& reader, const ArchiveCliOptions& options, std::ostream& out, std::ostream& err) {
  auto summary = reader.Summarize();
  if (!summary.ok()) {
    err << "rover_cli: " << summary.status().message() << "\n";
    return kFailed;
  }
  const double span_s = (summary->last_wall_us - summary->first_wall_us) * 1e-6;
  if (options.json) {
    out << "{\"file\":" << JsonString(reader.path()) << ",\"schema\":" << summary->schema_version
        << ",\"runs\":" << summary->runs << ",\"envelopes\":" << summary->envelopes
        << ",\"commands\":" << summary->commands << ",\"first_wall_us\":" << summary->first_wall_us
        << ",\"last_wall_us\":" << summary->last_wall_us << ",\"state_keys\":[";
    for (std::size_t i = 0; i < summary->state_keys.size(); ++i) {
      out << (i ? "," : "") << JsonString(summary->state_keys[i]);
    }
    out << "]}\n";
    for (const auto& k : summary->kinds) {
      out << "{\"kind\":" << JsonString(k.kind) << ",\"count\":" << k.count << ",\"bytes\":" << k.bytes
          << ",\"pruned\":" << k.pruned << ",\"first_rover_time_s\":" << Number(k.first_rover_time_s)
          << ",\"last_rover_time_s\":" << Number(k.last_rover_time_s) << "}\n";
    }
    return kDone;
  }
  char line[256];
  std::snprintf(line, sizeof(line), "%s: schema %d, %lld run(s), %lld envelopes over %.1f s, %lld commands\n",
                reader.path().c_str(), summary->schema_version, static_cast<long long>(summary->runs),
                static_cast<long long>(summary->envelopes), span_s, static_cast<long long>(summary->commands));
  out << line;
  std::snprintf(line, sizeof(line), "  %-12s %9s %12s %8s  %s\n", "kind", "count", "bytes", "pruned", "rover time (s)");
  out << line;
  for (const auto& k : summary->kinds) {
    std::snprintf(line, sizeof(line), "  %-12s %9lld %12lld %8lld  %.1f .. %.1f\n", k.kind.c_str(),
                  static_cast<long long>(k.count), static_cast<long long>(k.bytes),
                  static_cast<long long>(k.pruned), k.first_rover_time_s, k.last_rover_time_s);
    out << line;
  }
  out << "  state kept for the next run:";
  if (summary->state_keys.empty()) out << " none";
  for (const auto& key : summary->state_keys) out << " " << key;
  out << "\n";
  return kDone;
}

int Export(ArchiveReader& reader, const ArchiveCliOptions& options, std::ostream& out, std::ostream& err) {
  ArchiveReader::Filter filter;
  filter.kind = options.kind;
  filter.from_s = options.from_s;
  filter.to_s = options.to_s;
  if (options.format == "tum") {
    if (!filter.kind.empty() && filter.kind != "telemetry") {
      err << "rover_cli: --format tum exports the telemetry's pose estimate; --kind must be telemetry\n";
      return kUsage;
    }
    filter.kind = "telemetry";
  }
  if (options.format == "csv") out << "id,wall_us,rover_time_s,direction,client_id,kind,bytes,pruned,summary\n";
  if (options.format == "tum") out << "# timestamp x y z qx qy qz qw (rover time s; the pose estimate)\n";
  Status s = reader.ForEach(filter, [&](const ArchiveReader::Row& row) {
    if (options.format == "json") {
      out << "{\"id\":" << row.id << ",\"wall_us\":" << row.wall_us << ",\"rover_time_s\":" << Number(row.rover_time_s)
          << ",\"direction\":\"" << (row.sent ? "sent" : "received") << "\",\"client_id\":" << row.client_id
          << ",\"kind\":" << JsonString(row.kind) << ",\"bytes\":" << row.bytes
          << ",\"pruned\":" << (row.pruned ? "true" : "false");
      if (!row.pruned) out << ",\"envelope\":" << Json(row.envelope);
      out << "}\n";
    } else if (options.format == "csv") {
      out << row.id << "," << row.wall_us << "," << Number(row.rover_time_s) << "," << (row.sent ? "sent" : "received")
          << "," << row.client_id << "," << row.kind << "," << row.bytes << "," << (row.pruned ? 1 : 0) << ","
          << CsvField(Summary(row)) << "\n";
    } else {
      const auto& t = row.envelope.telemetry();
      const double half = 0.5 * t.estimate().yaw_rad();
      char line[200];
      std::snprintf(line, sizeof(line), "%.6f %.6f %.6f 0 0 0 %.9f %.9f\n", t.rover_time_s(), t.estimate().x_m(),
                    t.estimate().y_m(), std::sin(half), std::cos(half));
      out << line;
    }
    return static_cast<bool>(out);
  });
  if (!s.ok()) {
    err << "rover_cli: " << s.message() << "\n";
    return kFailed;
  }
  return kDone;
}

int Commands(ArchiveReader& reader, const ArchiveCliOptions& options, std::ostream& out, std::ostream& err) {
  auto commands = reader.Commands();
  if (!commands.ok()) {
    err << "rover_cli: " << commands.status().message() << "\n";
    return kFailed;
  }
  for (const auto& c : *commands) {
    if (options.json) {
      out << "{\"client\":" << c.client_id << ",\"seq\":" << c.seq << ",\"command\":" << JsonString(c.command)
          << ",\"state\":" << JsonString(c.state) << ",\"reason\":" << JsonString(c.reason) << ",\"message\":" << JsonString(c.message)
          << ",\"first_wall_us\":" << c.first_wall_us << ",\"last_wall_us\":" << c.last_wall_us << ",\"states\":[";
      for (std::size_t i = 0; i < c.states.size(); ++i) out << (i ? "," : "") << JsonString(c.states[i]);
      out << "]}\n";
    } else {
      std::string path;
      for (const auto& s : c.states) path += (path.empty() ? "" : " > ") + s;
      out << "client " << c.client_id << " #" << c.seq << " " << c.command << ": " << c.state;
      if (c.reason != "REASON_NONE") out << " (" << c.reason << ")";
      if (!c.message.empty()) out << ": " << c.message;
      out << "   [" << path << "]\n";
    }
  }
  return kDone;
}

int Check(ArchiveReader& reader, const ArchiveCliOptions& options, std::ostream& out, std::ostream& err) {
  auto result = reader.IntegrityCheck();
  if (!result.ok()) {
    err << "rover_cli: " << result.status().message() << "\n";
    return kFailed;
  }
  if (options.json) {
    out << "{\"file\":" << JsonString(reader.path()) << ",\"integrity\":" << JsonString(*result) << "}\n";
  } else {
    out << reader.path() << ": integrity " << *result << "\n";
  }
  return *result == "ok" ? kDone : kFailed;
}

}  // namespace

std::string ArchiveCommandHelp() {
  return "Archive (reads a mission archive file, no connection):\n"
         "  archive list FILE                 what the archive holds, by kind\n"
         "  archive export FILE [--format json|csv|tum] [--kind K] [--from T] [--to T]\n"
         "                                    envelopes one a line; T in rover seconds; tum: the pose estimate\n"
         "  archive commands FILE             every command with its final state, reason and states\n"
         "  archive check FILE                SQLite's integrity check (exit 1 unless ok)\n";
}

int RunArchiveCommand(const std::vector<std::string>& words, const ArchiveCliOptions& options, std::ostream& out,
                      std::ostream& err) {
  if (words.size() != 3 || (words[1] != "list" && words[1] != "export" && words[1] != "commands" &&
                            words[1] != "check")) {
    err << "rover_cli: usage: archive list|export|commands|check FILE\n";
    return kUsage;
  }
  if (options.format != "json" && options.format != "csv" && options.format != "tum") {
    err << "rover_cli: --format must be json, csv or tum, not '" << options.format << "'\n";
    return kUsage;
  }
  if (!options.kind.empty() && EnvelopeKindFromName(options.kind) < 0) {
    err << "rover_cli: --kind '" << options.kind
        << "' is not an envelope kind (telemetry, ack, event, command, heartbeat, stereo_pair, ...)\n";
    return kUsage;
  }
  if (options.from_s && options.to_s && *options.from_s > *options.to_s) {
    err << "rover_cli: --from is after --to\n";
    return kUsage;
  }
  auto reader = ArchiveReader::Open(words[2]);
  if (!reader.ok()) {
    err << "rover_cli: " << reader.status().message() << "\n";
    return kFailed;
  }
  if (!(*reader)->note().empty()) err << "rover_cli: " << (*reader)->note() << "\n";
  if (words[1] == "list") return List(**reader, options, out, err);
  if (words[1] == "export") return Export(**reader, options, out, err);
  if (words[1] == "commands") return Commands(**reader, options, out, err);
  return Check(**reader, options, out, err);
}

}  // namespace rover
