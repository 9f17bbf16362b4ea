#include "tests/support/loopback_server.h"

#include <stdexcept>

#include <spdlog/spdlog.h>

#include "common/options/options_loader.h"

namespace rover::testing {

proto::RoverConfig TestConfig() {
  proto::RoverConfig config;
  const Status loaded = LoadLayeredOptions(std::string(ROVER_SOURCE_DIR) + "/deploy/config", {}, &config);
  if (!loaded.ok()) throw std::runtime_error(loaded.message());
  config.mutable_server()->set_heartbeat_period_s(0.2);
  config.mutable_server()->set_heartbeats_until_lost(3);
  config.mutable_server()->set_telemetry_period_s(0.05);
  config.mutable_server()->set_hello_timeout_s(2.0);
  return config;
}

LoopbackServer::LoopbackServer(const proto::RoverConfig& config, std::uint16_t port) : config_(config) {
  spdlog::set_level(spdlog::level::warn);
  const auto& sim = config_.sim();
  clock_ = std::make_unique<SimClock>(sim.real_time_factor());
  const Pose2 start{sim.start_x_m(), sim.start_y_m(), DegToRad(sim.start_yaw_deg())};
  drive_ = std::make_unique<KinematicDrive>(clock_.get(), sim.forward_speed_m_per_s(),
                                            DegToRad(sim.turn_rate_deg_per_s()), start);
  hardware_.clock = clock_.get();
  hardware_.drive = drive_.get();
  hardware_.ground_truth = drive_.get();
  state_ = std::make_unique<RoverStateStore>(start);
  server_ = std::make_unique<RoverServer>(io_, config_, &hardware_, state_.get());
  const Status listening = server_->Listen("127.0.0.1", port);
  if (!listening.ok()) throw std::runtime_error(listening.message());
  for (int i = 0; i < 2; ++i) threads_.emplace_back([this] { io_.run(); });
}

LoopbackServer::~LoopbackServer() {
  server_->Stop("test over");
  io_.stop();
  for (auto& t : threads_) t.join();
  server_.reset();
}

}  // namespace rover::testing
