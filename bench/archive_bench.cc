// The mission archive's costs. Run on one core (docs/archive.md):
//   taskset -c 0 build/bin/archive_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Targets: >= 20,000 telemetry envelopes a second recorded (BM_RecordTelemetry, items_per_second,
// the writer's thread included: it shares the core), and a command's ack round trip with
// recording on within 10% of recording off (BM_AckRoundTrip/1 against /0).
#include <filesystem>
#include <memory>

#include <benchmark/benchmark.h>

#include "common/framing/frame_codec.h"
#include "ground_station/link/rover_link.h"
#include "rover_server/archive/archive_writer.h"
#include "tests/support/loopback_server.h"

namespace rover {
namespace {

std::string BenchPath(const std::string& name) {
  const std::string path = (std::filesystem::temp_directory_path() / ("archive_bench_" + name + ".rover-archive")).string();
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
  return path;
}

// A telemetry envelope as the server fills it (pose, truth, activity, no arm).
proto::Envelope Telemetry(int i) {
  proto::Envelope e = NewEnvelope();
  auto* t = e.mutable_telemetry();
  t->set_rover_time_s(0.2 * i);
  t->mutable_estimate()->set_x_m(0.001 * i);
  t->mutable_estimate()->set_y_m(3.0);
  t->mutable_estimate()->set_yaw_rad(0.1);
  t->mutable_ground_truth()->set_x_m(0.001 * i);
  t->mutable_ground_truth()->set_y_m(3.01);
  t->set_odometer_m(0.001 * i);
  t->set_active_command("drive_forward");
  t->set_active_progress_pct(40);
  t->set_connected_clients(2);
  return e;
}

void BM_RecordTelemetry(benchmark::State& state) {
  proto::ArchiveOptions options = DefaultArchiveOptions();
  options.set_max_queued(1u << 24);  // measure the writer, not the drop policy
  auto writer = ArchiveWriter::Open(BenchPath("telemetry"), options, "bench");
  if (!writer.ok()) {
    state.SkipWithError(writer.status().message().c_str());
    return;
  }
  constexpr int kBatch = 10000;
  int i = 0;
  for (auto _ : state) {
    for (int k = 0; k < kBatch; ++k) (*writer)->Record(EnvelopeRecorder::Direction::kSent, 0, Telemetry(i++));
    (*writer)->Flush();  // the time counts until it is all on disk
  }
  const ArchiveWriter::Stats stats = (*writer)->stats();
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kBatch);
  state.counters["dropped"] = static_cast<double>(stats.dropped);
  state.counters["commits"] = static_cast<double>(stats.commits);
}
BENCHMARK(BM_RecordTelemetry)->Unit(benchmark::kMillisecond)->UseRealTime();

// One ack recorded durably (committed on the caller's thread before it returns), with the
// command it answers: the archive's share of a command's ack latency.
void BM_RecordDurableAck(benchmark::State& state) {
  auto writer = ArchiveWriter::Open(BenchPath("durable"), DefaultArchiveOptions(), "bench");
  if (!writer.ok()) {
    state.SkipWithError(writer.status().message().c_str());
    return;
  }
  std::uint32_t seq = 0;
  for (auto _ : state) {
    proto::Envelope command = NewEnvelope();
    command.mutable_command()->set_sequence(++seq);
    command.mutable_command()->mutable_take_authority();
    (*writer)->Record(EnvelopeRecorder::Direction::kReceived, 1, command);
    proto::Envelope ack = NewEnvelope();
    ack.mutable_ack()->set_client_id(1);
    ack.mutable_ack()->set_sequence(seq);
    ack.mutable_ack()->set_state(proto::ACK_COMPLETED);
    ack.mutable_ack()->set_command_name("take_authority");
    (*writer)->RecordDurable(EnvelopeRecorder::Direction::kSent, 0, ack);
  }
}
BENCHMARK(BM_RecordDurableAck)->Unit(benchmark::kMicrosecond)->UseRealTime();

// A command's round trip through a loopback server to its final ack: `take_authority` is decided
// on the server's strand and acked at once, so the time is the link, the server and (with
// recording) the received command's record and the ack's durable commit.
void BM_AckRoundTrip(benchmark::State& state) {
  const bool recording = state.range(0) != 0;
  std::unique_ptr<ArchiveWriter> writer;
  ServerPersistence persistence;
  if (recording) {
    auto opened = ArchiveWriter::Open(BenchPath("acks"), DefaultArchiveOptions(), "bench");
    if (!opened.ok()) {
      state.SkipWithError(opened.status().message().c_str());
      return;
    }
    writer = std::move(opened).value();
    persistence.recorder = writer.get();
  }
  // Plain TCP and no rate limit: this measures the archive's cost, not TLS's (security_bench) or
  // the per-client limit's.
  proto::RoverConfig config = testing::TestPlainConfig();
  config.mutable_server()->set_commands_per_s(0);
  config.mutable_server()->set_telemetry_period_s(0.2);  // 5 Hz, as a mission's
  testing::LoopbackServer server(config, 0, persistence);
  LinkOptions link_options;
  link_options.port = server.port();
  RoverLink link(link_options);
  if (!link.Connect().ok()) {
    state.SkipWithError("cannot connect");
    return;
  }
  proto::Command command;
  command.mutable_take_authority();
  for (auto _ : state) {
    auto ack = link.Execute(command, 5.0);
    if (!ack.ok() || ack->state() != proto::ACK_COMPLETED) {
      state.SkipWithError("no ack");
      break;
    }
  }
  state.SetLabel(recording ? "recording" : "no archive");
}
BENCHMARK(BM_AckRoundTrip)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime()->MinTime(2.0);

}  // namespace
}  // namespace rover

BENCHMARK_MAIN();
