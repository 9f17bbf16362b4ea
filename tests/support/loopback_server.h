#pragma once

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>

#include "ground_station/link/rover_link.h"
#include "proto/options.pb.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/hardware/rover_hardware.h"
#include "rover_server/server/rover_server.h"
#include "rover_server/behaviors/perception_service.h"
#include "rover_server/sim/sim_rover.h"

namespace rover::testing {

// The deploy/config defaults with quicker heartbeats (so link-loss tests finish in seconds), on
// the flat test yard (tests/data/worlds) with the ideal drive: the rover starts at (0.5, 3.0),
// facing east, and goes exactly where it is told. No look after each motion (see the .cc).
// The server runs TLS with the test PKI's server certificate (tests/support/test_pki.h): links
// connect with TestLinkOptions, or set LinkOptions.tls from GetTestPki() themselves.
proto::RoverConfig TestConfig();
// TestConfig on plain TCP (server.tls.plain_tcp, loopback): for tests that write the framing by
// hand (RawClient) to test what lies past the transport.
proto::RoverConfig TestPlainConfig();

// Options of a link to a TestConfig server on `port`, presenting the test PKI's commander
// certificate (the observer's with `observer_certificate`).
LinkOptions TestLinkOptions(std::uint16_t port, const std::string& name = "test",
                            bool request_authority = true, bool observer_certificate = false);

// The flat test yard's path.
std::string TestWorldPath();

// A RoverServer on 127.0.0.1 (port 0 unless told otherwise) over the simulated rover, running on
// its own threads for the life of the object.
class LoopbackServer {
 public:
  explicit LoopbackServer(const proto::RoverConfig& config = TestConfig(), std::uint16_t port = 0,
                          ServerPersistence persistence = {});
  ~LoopbackServer();

  std::uint16_t port() const { return server_->port(); }
  RoverServer& server() { return *server_; }
  SimRover& sim() { return *sim_; }
  RoverStateStore& state() { return *state_; }
  const proto::RoverConfig& config() const { return config_; }

 private:
  proto::RoverConfig config_;
  std::unique_ptr<SimRover> sim_;
  std::unique_ptr<PerceptionService> perception_;
  std::unique_ptr<RoverStateStore> state_;
  boost::asio::io_context io_;
  std::unique_ptr<RoverServer> server_;
  std::vector<std::thread> threads_;
};

}  // namespace rover::testing
