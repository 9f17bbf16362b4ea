#pragma once

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>

#include "proto/options.pb.h"
#include "rover_server/behaviors/rover_state.h"
#include "rover_server/hardware/rover_hardware.h"
#include "rover_server/server/rover_server.h"
#include "rover_server/sim/kinematic_drive.h"
#include "rover_server/sim/sim_clock.h"

namespace rover::testing {

// The deploy/config defaults, with quicker heartbeats so link-loss tests finish in seconds.
proto::RoverConfig TestConfig();

// A RoverServer on 127.0.0.1 (port 0 unless told otherwise) over the kinematic simulated drive,
// running on its own threads for the life of the object.
class LoopbackServer {
 public:
  explicit LoopbackServer(const proto::RoverConfig& config = TestConfig(), std::uint16_t port = 0);
  ~LoopbackServer();

  std::uint16_t port() const { return server_->port(); }
  RoverServer& server() { return *server_; }
  KinematicDrive& drive() { return *drive_; }
  RoverStateStore& state() { return *state_; }
  const proto::RoverConfig& config() const { return config_; }

 private:
  proto::RoverConfig config_;
  std::unique_ptr<SimClock> clock_;
  std::unique_ptr<KinematicDrive> drive_;
  RoverHardware hardware_;
  std::unique_ptr<RoverStateStore> state_;
  boost::asio::io_context io_;
  std::unique_ptr<RoverServer> server_;
  std::vector<std::thread> threads_;
};

}  // namespace rover::testing
