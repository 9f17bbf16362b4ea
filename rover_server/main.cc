// Composition root: loads the options, wires a hardware backend (the simulated Mars yard), the
// autonomy and the server, and runs until SIGINT or SIGTERM.
#include <chrono>
#include <csignal>
#include <filesystem>
#include <functional>
#include <cstdio>
#include <iostream>
#include <memory>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "common/net/dev_pki.h"
#include "common/options/options_loader.h"
#include "proto/archive.pb.h"
#include "proto/options.pb.h"
#include "rover_server/archive/archive_files.h"
#include "rover_server/archive/archive_writer.h"
#include "rover_server/behaviors/drive_options.h"
#include "rover_server/behaviors/executive.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/ground_truth/sky_image_source.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/behaviors/safety_options.h"
#include "rover_server/behaviors/stereo_target_tracker.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/manipulation/manipulation_options.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/server/rover_server.h"
#include "rover_server/server/server_options.h"
#include "rover_server/sim/sim_options.h"
#include "rover_server/sim/sim_rover.h"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitConfig = 2;
constexpr int kExitListen = 3;
constexpr int kExitArchive = 4;

rover::Status ValidateConfig(const rover::proto::RoverConfig& config) {
  if (auto s = rover::ValidateServerOptions(config.server()); !s.ok()) return s;
  if (auto s = rover::ValidateDriveOptions(config.drive()); !s.ok()) return s;
  if (auto s = rover::ValidateEstimationOptions(config.estimation()); !s.ok()) return s;
  if (auto s = rover::ValidatePlanningOptions(config.planning()); !s.ok()) return s;
  if (auto s = rover::ValidateSafetyOptions(config.safety()); !s.ok()) return s;
  if (auto s = rover::ValidateExecutiveOptions(rover::ResolveExecutiveOptions(config.executive())); !s.ok()) return s;
  if (auto s = rover::ValidateManipulationOptions(rover::ResolveManipulationOptions(config.manipulation())); !s.ok()) {
    return s;
  }
  return rover::ValidateSimOptions(config.sim());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rover_server: runs the rover's autonomy and serves ground stations over TCP "
               "(length-framed Protobuf over TLS 1.3 with client certificates). Prints 'listening on HOST:PORT' once ready."};
  std::string bind_address = "127.0.0.1";
  int port = 47800;
  std::string config_dir = rover::DefaultDeployDir() + "/config";
  std::vector<std::string> config_files;
  std::string log_level = "info";
  double real_time_factor = -1.0;
  long long seed = -1;
  std::string world_file;
  std::string state_dir;
  app.add_option("--bind", bind_address,
                 "address to listen on; the default listens on this machine only")
      ->capture_default_str();
  app.add_option("--port", port, "TCP port; 0 picks any free port")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--config-dir", config_dir, "directory whose *.textproto files are loaded first")
      ->capture_default_str();
  app.add_option("--config", config_files,
                 "RoverConfig text file(s) merged after --config-dir, later ones winning");
  app.add_option("--real-time", real_time_factor,
                 "simulated-time pace: 0 = as fast as possible, 1 = wall clock (overrides config)")
      ->check(CLI::Range(0.0, 1000.0));
  app.add_option("--seed", seed, "seed of the simulator's noise: drive slip, arm, cameras (overrides config)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--world", world_file, "World text file of the simulated yard (overrides config)")
      ->check(CLI::ExistingFile);
  app.add_option("--state-dir", state_dir,
                 "directory for what must survive a restart (the sample cache's record, sample_cache.lsrcache); "
                 "default: none, the cache lives in memory");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")->capture_default_str();
  // TLS (docs/security.md): the mission's CA and this server's certificate and key, PEM. Without
  // them the config's server.tls files, else the development PKI in var/pki/ (made on first use).
  rover::TlsFiles tls_flags;
  app.add_option("--ca", tls_flags.ca_file, "CA certificate clients' certificates must chain to (PEM)");
  app.add_option("--cert", tls_flags.cert_file, "this server's certificate (PEM)");
  app.add_option("--key", tls_flags.key_file, "this server's private key (PEM)");
  // The mission archive (docs/archive.md): one file a run in --archive-dir unless told otherwise.
  std::string archive_dir = (std::filesystem::path(rover::DefaultDeployDir()).parent_path() / "var" / "archive").string();
  std::string archive_file;
  std::vector<std::string> archive_configs;
  bool no_archive = false;
  bool fresh = false;
  double archive_cap_mib = -1.0;
  app.add_option("--archive-dir", archive_dir, "folder for this run's archive file (one file a run)")
      ->capture_default_str();
  auto* archive_opt = app.add_option("--archive", archive_file,
                                     "record into this file instead (created, or appended to and migrated)");
  auto* no_archive_flag = app.add_flag("--no-archive", no_archive, "record nothing, keep no state across restarts");
  archive_opt->excludes(no_archive_flag);
  app.add_flag("--fresh", fresh, "start without the previous run's state (samples, cache, arm homing, world map)");
  app.add_option("--archive-cap-mib", archive_cap_mib,
                 "prune images, then maps, once the archive holds this many MiB (default from the archive config)")
      ->check(CLI::PositiveNumber);
  app.add_option("--archive-config", archive_configs,
                 "ArchiveOptions text file(s) merged over deploy/config/archive/*.textproto");
  try {
    app.parse(argc, argv);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a tool's own result, already reported
  } catch (const CLI::ParseError& e) {
    // --help exits 0; any usage error exits 2 (CLI11's own codes are not ours).
    return app.exit(e) == 0 ? 0 : 2;
  }

  // Logs go to stderr: stdout carries only the 'listening on' line scripts wait for.
  spdlog::set_default_logger(spdlog::stderr_color_mt("rover_server"));
  spdlog::set_level(spdlog::level::from_str(log_level));
  spdlog::set_pattern("%H:%M:%S.%e %^%l%$ %v");

  // Every part's documented defaults first; the text files merge over them field by field.
  rover::proto::RoverConfig config = rover::SimRover::DefaultConfig();
  *config.mutable_perception() = rover::DefaultPerceptionOptions();
  *config.mutable_estimation() = rover::DefaultEstimationOptions();
  *config.mutable_planning() = rover::DefaultPlanningOptions();
  *config.mutable_safety() = rover::DefaultSafetyOptions();
  if (auto s = rover::LoadLayeredOptions(config_dir, config_files, &config); !s.ok()) {
    std::cerr << "rover_server: configuration error: " << s.message() << "\n";
    return kExitConfig;
  }
  if (real_time_factor >= 0.0) config.mutable_sim()->set_real_time_factor(real_time_factor);
  if (seed >= 0) config.mutable_sim()->set_seed(static_cast<std::uint64_t>(seed));
  if (!world_file.empty()) {
    config.mutable_sim()->set_world_file(std::filesystem::absolute(world_file).string());
  }
  if (!state_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(state_dir, error);
    if (error) {
      std::cerr << "rover_server: cannot create the state directory " << state_dir << ": " << error.message() << "\n";
      return kExitConfig;
    }
    config.mutable_manipulation()->set_cache_record_file(
        (std::filesystem::absolute(state_dir) / "sample_cache.lsrcache").string());
  }
  if (auto s = ValidateConfig(config); !s.ok()) {
    std::cerr << "rover_server: invalid configuration: " << s.message() << "\n";
    return kExitConfig;
  }
  rover::proto::TlsOptions* tls = config.mutable_server()->mutable_tls();
  if (!tls_flags.empty() && tls->plain_tcp()) {
    std::cerr << "rover_server: --ca/--cert/--key given but the config says server.tls.plain_tcp\n";
    return kExitConfig;
  }
  if (!tls->plain_tcp()) {
    const rover::TlsFiles configured{tls->ca_file(), tls->cert_file(), tls->key_file()};
    auto files = rover::ResolveTlsFiles(tls_flags.empty() ? configured : tls_flags, "server", std::cerr);
    if (!files.ok()) {
      std::cerr << "rover_server: " << files.status().message() << "\n";
      return kExitConfig;
    }
    tls->set_ca_file(files->ca_file);
    tls->set_cert_file(files->cert_file);
    tls->set_key_file(files->key_file);
  }

  // Hardware: the simulated Mars yard.
  auto sim = rover::SimRover::Create(config, rover::DefaultDeployDir());
  if (!sim.ok()) {
    std::cerr << "rover_server: cannot build the simulated yard: " << sim.status().message() << "\n";
    return kExitConfig;
  }
  rover::SimRover& yard = **sim;
  rover::RoverHardware& hardware = yard.hardware();
  const rover::Pose2 start = yard.start_pose();

  // Autonomy and server.
  auto perception = rover::PerceptionService::Create(config.perception(), rover::DefaultDeployDir());
  if (!perception.ok()) {
    std::cerr << "rover_server: perception: " << perception.status().message() << "\n";
    return kExitConfig;
  }
  // The sky camera's view for the console, through its floor calibration (ground-truth tooling).
  if (!config.perception().sky_calibration_file().empty()) {
    auto sky = rover::MakeSkyImageSource(hardware.sky, config.perception().sky_calibration_file(),
                                         rover::DefaultDeployDir());
    if (!sky.ok()) {
      std::cerr << "rover_server: sky camera: " << sky.status().message() << "\n";
      return kExitConfig;
    }
    (*perception)->SetSkySource(*sky);
  }
  // The archive, before the server: a command's acceptance is recorded before its ack leaves.
  std::unique_ptr<rover::ArchiveWriter> archive;
  rover::ServerPersistence persistence;
  persistence.restore = !fresh;
  if (!no_archive) {
    rover::proto::ArchiveOptions archive_options = rover::DefaultArchiveOptions();
    // The archive's defaults sit in their own folder: RoverConfig's loader reads config_dir's files.
    const std::string archive_config_dir =
        std::filesystem::is_directory(config_dir + "/archive") ? config_dir + "/archive" : "";
    if (auto s = rover::LoadLayeredOptions(archive_config_dir, archive_configs, &archive_options); !s.ok()) {
      std::cerr << "rover_server: archive configuration error: " << s.message() << "\n";
      return kExitConfig;
    }
    if (archive_cap_mib > 0.0) archive_options.set_cap_bytes(static_cast<std::uint64_t>(archive_cap_mib * (1 << 20)));
    if (auto s = rover::ValidateArchiveOptions(archive_options); !s.ok()) {
      std::cerr << "rover_server: invalid archive configuration: " << s.message() << "\n";
      return kExitConfig;
    }
    std::string path = archive_file;
    if (path.empty()) {
      auto made = rover::NewArchivePath(archive_dir);
      if (!made.ok()) {
        std::cerr << "rover_server: " << made.status().message() << "\n";
        return kExitArchive;
      }
      path = *made;
    }
    auto opened = rover::ArchiveWriter::Open(path, archive_options, config.server().server_name());
    if (!opened.ok()) {
      std::cerr << "rover_server: cannot record the mission archive: " << opened.status().message()
                << "\n(use another --archive file, or --no-archive)\n";
      return kExitArchive;
    }
    archive = std::move(opened).value();
    archive->SetRoverClock([&hardware] { return hardware.clock ? hardware.clock->NowS() : 0.0; });
    persistence.recorder = archive.get();
    persistence.state = archive.get();
    persistence.notes.push_back("recording to " + path);
    // One file a run: the state comes from the newest earlier run in the folder, copied into this
    // file so that each archive holds the state it started from. An --archive file holds its own.
    if (!fresh && archive_file.empty()) {
      if (auto previous = rover::PreviousArchive(archive_dir, path)) {
        auto copied = archive->ImportStateFrom(*previous);
        if (copied.ok()) {
          if (*copied > 0) persistence.notes.push_back("state taken from " + *previous);
        } else {
          persistence.notes.push_back("the previous run's state could not be read (" + copied.status().message() +
                                      "); starting without it");
        }
      }
    }
  }
  rover::RoverStateStore state(start, config.estimation());
  boost::asio::io_context io;
  rover::RoverServer server(io, config, &hardware, &state, perception->get(), persistence);
  // The navigation routines keep inside the simulated yard; the Welcome tells consoles its size.
  server.SetYard({yard.world().size_x_m(), yard.world().size_y_m(), yard.world().spec().name()});
  // The deployment re-locates its sample through the stereo cameras, as the arm evaluation measures it.
  rover::StereoTargetTracker tracker(hardware.stereo, perception->get());
  server.SetArmTracker(&tracker);
  if (archive) {
    archive->SetFailureSink([&server](const std::string& why) {
      server.PublishEvent(rover::proto::SEVERITY_WARNING_HI, "archive",
                          "recording stopped: " + why + "; the rover carries on without it");
    });
  }
  if (auto s = server.Listen(bind_address, static_cast<std::uint16_t>(port)); !s.ok()) {
    std::cerr << "rover_server: " << s.message() << "\n";
    return kExitListen;
  }
  // Signal handling is in place before the port is announced: a script that reads the line and
  // sends SIGTERM at once must get a clean shutdown, not the default kill.
  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  boost::asio::steady_timer backstop(io);
  std::function<void()> wait_for_sessions;  // outlives the signal handler that starts it
  signals.async_wait([&](boost::system::error_code ec, int signal_number) {
    if (ec) return;
    spdlog::info("signal {} received, shutting down", signal_number);
    server.Stop("the rover server is shutting down");
    // Sessions flush their goodbyes and close; a client that does not read holds us up for two
    // seconds at most.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    wait_for_sessions = [&, deadline] {
      if (server.session_count() == 0 || std::chrono::steady_clock::now() > deadline) {
        io.stop();
        return;
      }
      backstop.expires_after(std::chrono::milliseconds(20));
      backstop.async_wait([&](boost::system::error_code) { wait_for_sessions(); });
    };
    wait_for_sessions();
  });

  std::printf("listening on %s:%u\n", bind_address.c_str(), static_cast<unsigned>(server.port()));
  std::fflush(stdout);
  spdlog::info("rover_server ready on {}:{}: simulated rover in '{}' ({}), seed {}, real-time factor {}",
               bind_address, server.port(), yard.world().spec().name(), yard.world_path(), config.sim().seed(),
               config.sim().real_time_factor());

  std::vector<std::thread> threads;
  const unsigned extra = std::max(1u, std::thread::hardware_concurrency()) - 1;
  for (unsigned i = 0; i < std::min(extra, 3u); ++i) threads.emplace_back([&] { io.run(); });
  io.run();
  for (auto& t : threads) t.join();
  if (archive) archive->SetFailureSink(nullptr);  // the server goes first; its last acks still record
  spdlog::info("rover_server stopped");
  return kExitOk;
}
