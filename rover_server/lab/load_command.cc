#include "rover_server/lab/load_command.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/net/dev_pki.h"
#include "ground_station/link/rover_link.h"

namespace rover {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

struct LoadArgs {
  int observers = 32;
  double duration_s = 30.0;
  double stereo_hz = 2.0;
  double commands_hz = 10.0;
  double sample_s = 10.0;
  bool json = false;
  bool archive = true;
  int bulk_write_slots = -1;  // -1: the server's configured server.bulk_write_slots
  std::string server_bin;
  TlsFiles server_tls, commander_tls, observer_tls;
};

// The server as a child process, so its CPU and memory are its own.
class ServerProcess {
 public:
  ~ServerProcess() { Stop(); }
  Status Start(const std::vector<std::string>& argv) {
    int out[2];
    if (pipe(out) != 0) return Status::Error("pipe failed");
    pid_ = fork();
    if (pid_ < 0) return Status::Error("fork failed");
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      std::vector<char*> args;
      for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    close(out[1]);
    out_ = fdopen(out[0], "r");
    char line[512];
    // rover_server prints one line once it listens (or exits).
    while (fgets(line, sizeof(line), out_)) {
      const std::string text = line;
      if (text.rfind("listening on ", 0) == 0) {
        port_ = static_cast<std::uint16_t>(std::stoi(text.substr(text.rfind(':') + 1)));
        return Status::Ok();
      }
    }
    return Status::Error("rover_server exited before it listened");
  }
  void Stop() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    if (out_) fclose(out_);
    out_ = nullptr;
  }
  std::uint16_t port() const { return port_; }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
  std::uint16_t port_ = 0;
};

struct Sample {
  double t_s;
  double cpu_pct;  // of one core, since the previous sample
  double rss_mib;
};

// utime + stime of a process, seconds.
double CpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');
  if (close == std::string::npos) return 0.0;
  std::istringstream fields(text.substr(close + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; fields >> field; ++i) {
    if (i == 14) utime = std::stod(field);
    if (i == 15) {
      stime = std::stod(field);
      break;
    }
  }
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double RssMib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

int RunLoad(const LoadArgs& args) {
  const std::string config_path = (fs::temp_directory_path() / ("rover_load_" + std::to_string(getpid()) + ".textproto")).string();
  {
    std::ofstream config(config_path);
    config << "server {\n  stream_stereo_period_s: " << 1.0 / args.stereo_hz
           << "\n  max_sessions: " << args.observers + 8 << "\n";
    if (args.bulk_write_slots >= 0) config << "  bulk_write_slots: " << args.bulk_write_slots << "\n";
    config << "}\n";
  }
  const std::string archive_dir = (fs::temp_directory_path() / ("rover_load_archive_" + std::to_string(getpid()))).string();
  std::vector<std::string> argv{args.server_bin, "--port", "0", "--log-level", "warn", "--config", config_path,
                                "--ca", args.server_tls.ca_file, "--cert", args.server_tls.cert_file, "--key",
                                args.server_tls.key_file};
  if (args.archive) {
    argv.insert(argv.end(), {"--archive-dir", archive_dir, "--fresh"});
  } else {
    argv.push_back("--no-archive");
  }
  ServerProcess server;
  if (Status s = server.Start(argv); !s.ok()) {
    std::cerr << "rover_lab load: " << s.message() << "\n";
    return kExitFailed;
  }
  std::vector<std::unique_ptr<RoverLink>> observers;
  std::atomic<std::uint64_t> pairs_received{0}, telemetry_received{0};
  for (int i = 0; i < args.observers; ++i) {
    LinkOptions o;
    o.port = server.port();
    o.client_name = "load-observer-" + std::to_string(i);
    o.request_authority = false;
    o.tls = args.observer_tls;
    auto link = std::make_unique<RoverLink>(o);
    link->OnData([&](const proto::Envelope& e) { pairs_received += e.has_stereo_pair(); });
    link->OnTelemetry([&](const proto::Telemetry&) { ++telemetry_received; });
    if (Status s = link->Connect(); !s.ok()) {
      std::cerr << "rover_lab load: observer " << i << ": " << s.message() << "\n";
      return kExitFailed;
    }
    observers.push_back(std::move(link));
  }
  LinkOptions c;
  c.port = server.port();
  c.client_name = "load-commander";
  c.tls = args.commander_tls;
  RoverLink commander(c);
  if (Status s = commander.Connect(); !s.ok()) {
    std::cerr << "rover_lab load: commander: " << s.message() << "\n";
    return kExitFailed;
  }
  // Sampled on its own thread at 1 Hz; the commander's loop must not wait on /proc.
  std::vector<Sample> samples;
  std::atomic<bool> done{false};
  const auto start = Clock::now();
  std::thread sampler([&] {
    double last_cpu = CpuSeconds(server.pid());
    auto last_t = Clock::now();
    while (!done) {
      std::this_thread::sleep_for(std::chrono::seconds(1));
      const double cpu = CpuSeconds(server.pid());
      const auto now = Clock::now();
      const double dt = std::chrono::duration<double>(now - last_t).count();
      samples.push_back({std::chrono::duration<double>(now - start).count(), 100.0 * (cpu - last_cpu) / dt,
                         RssMib(server.pid())});
      last_cpu = cpu;
      last_t = now;
    }
  });
  // The commander's command: one that the server answers at once (authority it already holds),
  // so the latency is the link's and the server's, not a behaviour's.
  std::vector<double> latencies_ms;
  int sent = 0, lost = 0, rejected = 0;
  const auto period = std::chrono::duration<double>(1.0 / args.commands_hz);
  auto next = Clock::now();
  while (Clock::now() - start < std::chrono::duration<double>(args.duration_s)) {
    proto::Command take;
    take.mutable_take_authority();
    const auto t0 = Clock::now();
    auto sequence = commander.Send(take);
    ++sent;
    if (!sequence.ok()) {
      ++lost;
    } else if (auto ack = commander.AwaitFinal(*sequence, 5.0)) {
      latencies_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      rejected += ack->state() != proto::ACK_COMPLETED;
    } else {
      ++lost;
    }
    next += std::chrono::duration_cast<Clock::duration>(period);
    std::this_thread::sleep_until(next);
  }
  done = true;
  sampler.join();
  int cut_off = 0;
  for (const auto& link : observers) cut_off += link->state() != LinkState::kConnected;
  const bool commander_connected = commander.state() == LinkState::kConnected;
  observers.clear();
  commander.Close();
  server.Stop();
  std::error_code ignored;
  fs::remove(config_path, ignored);
  fs::remove_all(archive_dir, ignored);

  // RSS growth: the last tenth of the run against the second tenth (the first holds start-up).
  auto mean_rss = [&](double from, double to) {
    double sum = 0;
    int n = 0;
    for (const Sample& s : samples) {
      if (s.t_s >= from * args.duration_s && s.t_s <= to * args.duration_s) {
        sum += s.rss_mib;
        ++n;
      }
    }
    return n ? sum / n : 0.0;
  };
  const double rss_early = mean_rss(0.1, 0.2), rss_late = mean_rss(0.9, 1.0);
  const double rss_growth_pct = rss_early > 0 ? 100.0 * (rss_late - rss_early) / rss_early : 0.0;
  double cpu_sum = 0, rss_max = 0;
  for (const Sample& s : samples) {
    cpu_sum += s.cpu_pct;
    rss_max = std::max(rss_max, s.rss_mib);
  }
  const double cpu_mean = samples.empty() ? 0.0 : cpu_sum / samples.size();
  const double p50 = Percentile(latencies_ms, 0.50), p99 = Percentile(latencies_ms, 0.99);
  const double pairs_per_observer_s = static_cast<double>(pairs_received) / std::max(1, args.observers) / args.duration_s;
  if (args.json) {
    std::cout << "{\"observers\":" << args.observers << ",\"duration_s\":" << args.duration_s
              << ",\"stereo_hz\":" << args.stereo_hz << ",\"bulk_write_slots\":" << args.bulk_write_slots << ",\"commands_sent\":" << sent << ",\"acks_lost\":" << lost
              << ",\"acks_rejected\":" << rejected << ",\"ack_p50_ms\":" << p50 << ",\"ack_p99_ms\":" << p99
              << ",\"ack_max_ms\":" << Percentile(latencies_ms, 1.0) << ",\"observers_cut_off\":" << cut_off
              << ",\"commander_connected\":" << (commander_connected ? "true" : "false")
              << ",\"stereo_pairs_per_observer_s\":" << pairs_per_observer_s
              << ",\"server_cpu_mean_pct\":" << cpu_mean << ",\"server_rss_early_mib\":" << rss_early
              << ",\"server_rss_late_mib\":" << rss_late << ",\"server_rss_max_mib\":" << rss_max
              << ",\"server_rss_growth_pct\":" << rss_growth_pct << ",\"samples\":[";
    for (std::size_t i = 0; i < samples.size(); ++i) {
      std::cout << (i ? "," : "") << "{\"t_s\":" << samples[i].t_s << ",\"cpu_pct\":" << samples[i].cpu_pct
                << ",\"rss_mib\":" << samples[i].rss_mib << "}";
    }
    std::cout << "]}\n";
  } else {
    std::printf("load: %d observers + 1 commander over TLS for %.0f s, stereo pairs at %.1f Hz, commands at %.0f Hz\n",
                args.observers, args.duration_s, args.stereo_hz, args.commands_hz);
    std::printf("commander acks: %d sent, %d lost, %d not completed; latency p50 %.3f ms, p99 %.3f ms, max %.3f ms\n",
                sent, lost, rejected, p50, p99, Percentile(latencies_ms, 1.0));
    std::printf("observers cut off: %d; stereo pairs per observer %.2f/s\n", cut_off, pairs_per_observer_s);
    std::printf("server: CPU %.1f%% of a core on average; RSS %.1f MiB early, %.1f MiB late (%+.1f%%), max %.1f MiB\n",
                cpu_mean, rss_early, rss_late, rss_growth_pct, rss_max);
    const std::size_t every = std::max<std::size_t>(1, static_cast<std::size_t>(args.sample_s));
    for (std::size_t i = every - 1; i < samples.size(); i += every) {
      std::printf("  t=%6.0f s  cpu %5.1f%%  rss %6.1f MiB\n", samples[i].t_s, samples[i].cpu_pct, samples[i].rss_mib);
    }
  }
  return lost == 0 && cut_off == 0 && commander_connected ? 0 : kExitFailed;
}

}  // namespace

void AddLoadCommand(CLI::App& app) {
  auto args = std::make_shared<LoadArgs>();
  CLI::App* cmd = app.add_subcommand(
      "load", "rover_server under load: N observers and a commander over TLS, ack latency, CPU and RSS");
  cmd->add_option("--observers", args->observers, "observer connections")->check(CLI::Range(0, 1000))->capture_default_str();
  cmd->add_option("--duration", args->duration_s, "seconds")->check(CLI::Range(1.0, 86400.0))->capture_default_str();
  cmd->add_option("--stereo-hz", args->stereo_hz, "the camera's rate: stereo pairs a second to every client")
      ->check(CLI::Range(0.01, 100.0))
      ->capture_default_str();
  cmd->add_option("--commands-hz", args->commands_hz, "the commander's commands a second")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  cmd->add_option("--bulk-write-slots", args->bulk_write_slots,
                  "server.bulk_write_slots for this run (0: bulk frames ungated); default: the server's config")
      ->check(CLI::Range(-1, 1024))
      ->capture_default_str();
  cmd->add_option("--sample-every", args->sample_s, "seconds between the printed CPU/RSS lines")->capture_default_str();
  cmd->add_flag("--json", args->json, "one JSON object with every figure and the 1 s samples");
  cmd->add_flag("!--no-archive", args->archive, "run the server without its archive (default: recording, as missions do)");
  auto* ca = cmd->add_option("--ca", args->server_tls.ca_file, "CA (PEM); default: the development PKI");
  cmd->add_option("--server-cert", args->server_tls.cert_file, "server certificate (with --ca)")->needs(ca);
  cmd->add_option("--server-key", args->server_tls.key_file, "server key (with --ca)")->needs(ca);
  cmd->add_option("--commander-cert", args->commander_tls.cert_file, "")->needs(ca);
  cmd->add_option("--commander-key", args->commander_tls.key_file, "")->needs(ca);
  cmd->add_option("--observer-cert", args->observer_tls.cert_file, "")->needs(ca);
  cmd->add_option("--observer-key", args->observer_tls.key_file, "")->needs(ca);
  cmd->callback([args] {
    LoadArgs run = *args;
    char self[4096];
    const ssize_t n = readlink("/proc/self/exe", self, sizeof(self) - 1);
    run.server_bin = (fs::path(std::string(self, n > 0 ? static_cast<std::size_t>(n) : 0)).parent_path() / "rover_server").string();
    const std::string ca = run.server_tls.ca_file;
    run.commander_tls.ca_file = run.observer_tls.ca_file = ca;
    for (auto [files, identity] : {std::pair<TlsFiles*, const char*>{&run.server_tls, "server"},
                                   {&run.commander_tls, "commander"},
                                   {&run.observer_tls, "observer"}}) {
      auto resolved = ResolveTlsFiles(ca.empty() ? TlsFiles{} : *files, identity, std::cerr);
      if (!resolved.ok()) {
        std::cerr << "rover_lab load: " << resolved.status().message() << "\n";
        throw CLI::RuntimeError(kExitUsage);
      }
      *files = *resolved;
    }
    const int code = RunLoad(run);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace rover
