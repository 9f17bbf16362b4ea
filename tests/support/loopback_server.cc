#include "tests/support/loopback_server.h"

#include <stdexcept>

#include "rover_server/ground_truth/sky_image_source.h"

#include <spdlog/spdlog.h>

#include "common/options/options_loader.h"
#include "tests/support/test_pki.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/behaviors/safety_options.h"

namespace rover::testing {

proto::RoverConfig TestConfig() {
  proto::RoverConfig config = SimRover::DefaultConfig();
  *config.mutable_perception() = DefaultPerceptionOptions();
  *config.mutable_estimation() = DefaultEstimationOptions();
  *config.mutable_safety() = DefaultSafetyOptions();
  const Status loaded = LoadLayeredOptions(std::string(ROVER_SOURCE_DIR) + "/deploy/config", {}, &config);
  if (!loaded.ok()) throw std::runtime_error(loaded.message());
  config.mutable_server()->set_heartbeat_period_s(0.2);
  config.mutable_server()->set_heartbeats_until_lost(3);
  config.mutable_server()->set_telemetry_period_s(0.05);
  config.mutable_server()->set_hello_timeout_s(2.0);
  config.mutable_sim()->set_world_file(TestWorldPath());
  config.mutable_sim()->set_ideal_drive(true);
  // Looks cost a render each; the tests that want them ask (the `look` command works regardless).
  config.mutable_perception()->set_look_after_motion(false);
  const TestPki& pki = GetTestPki();
  config.mutable_server()->mutable_tls()->set_ca_file(pki.server.ca_file);
  config.mutable_server()->mutable_tls()->set_cert_file(pki.server.cert_file);
  config.mutable_server()->mutable_tls()->set_key_file(pki.server.key_file);
  return config;
}

proto::RoverConfig TestPlainConfig() {
  proto::RoverConfig config = TestConfig();
  config.mutable_server()->clear_tls();
  config.mutable_server()->mutable_tls()->set_plain_tcp(true);
  return config;
}

LinkOptions TestLinkOptions(std::uint16_t port, const std::string& name, bool request_authority,
                            bool observer_certificate) {
  LinkOptions o;
  o.port = port;
  o.client_name = name;
  o.request_authority = request_authority;
  o.connect_timeout_s = 3.0;
  o.tls = observer_certificate ? GetTestPki().observer : GetTestPki().commander;
  return o;
}

std::string TestWorldPath() { return std::string(ROVER_SOURCE_DIR) + "/tests/data/worlds/flat_test_yard.textproto"; }

LoopbackServer::LoopbackServer(const proto::RoverConfig& config, std::uint16_t port, ServerPersistence persistence)
    : config_(config) {
  spdlog::set_level(spdlog::level::warn);
  auto sim = SimRover::Create(config_, std::string(ROVER_SOURCE_DIR) + "/deploy");
  if (!sim.ok()) throw std::runtime_error(sim.status().message());
  sim_ = std::move(sim).value();
  state_ = std::make_unique<RoverStateStore>(sim_->start_pose(), config_.estimation());
  auto perception = PerceptionService::Create(config_.perception(), std::string(ROVER_SOURCE_DIR) + "/deploy");
  if (!perception.ok()) throw std::runtime_error(perception.status().message());
  perception_ = std::move(perception).value();
  auto sky = MakeSkyImageSource(sim_->hardware().sky, config_.perception().sky_calibration_file(),
                                std::string(ROVER_SOURCE_DIR) + "/deploy");
  if (!sky.ok()) throw std::runtime_error(sky.status().message());
  perception_->SetSkySource(*sky);
  server_ = std::make_unique<RoverServer>(io_, config_, &sim_->hardware(), state_.get(), perception_.get(),
                                          std::move(persistence));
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
