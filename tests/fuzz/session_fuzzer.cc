// A server session fed arbitrary bytes after its handshake: a valid hello goes first, then the
// input, as one byte stream, then the client's half of the connection closes. The session is the
// server's own (rover_server/server/session.cc) over an in-process socket pair, so its framing,
// envelope parsing and dispatch run exactly as behind a TCP port, without a port; the host takes
// the place of RoverServer and runs nothing. Checks, besides "no crash, leak or UB": no command
// reaches the host before its hello was welcomed, and the session closes, within 10 s.
//
// The first input byte picks the variant: bit 0 skips the hello (the stream before a handshake),
// bit 1 asks for authority in the hello. The rest is the stream.
#include <signal.h>
#include <sys/socket.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <spdlog/spdlog.h>

#include <google/protobuf/stubs/logging.h>

#include "common/framing/frame_codec.h"
#include "common/options/options_loader.h"
#include "proto/options.pb.h"
#include "rover_server/server/session.h"

namespace {

namespace asio = boost::asio;

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "session_fuzzer: %s\n", what.c_str());
  std::abort();
}

class CheckingHost : public rover::SessionHost {
 public:
  void OnHello(rover::Session&, const rover::proto::Hello& hello, rover::proto::Welcome* welcome) override {
    if (hello.protocol_version() != rover::proto::PROTOCOL_VERSION_CURRENT) Fail("a hello of another version welcomed");
    welcome->set_role(rover::proto::ROLE_OBSERVER);
  }
  void OnWelcomed(rover::Session& session) override {
    if (!session.welcomed()) Fail("OnWelcomed before the session counts as welcomed");
    welcomed = true;
  }
  void OnCommand(rover::Session&, const rover::proto::Command&) override {
    if (!welcomed) Fail("a command reached the host before the welcome");
    if (closed) Fail("a command reached the host after the session closed");
    ++commands;
  }
  void OnSessionClosed(rover::Session&, const std::string& reason, bool) override {
    if (reason.empty()) Fail("a session closed without a reason");
    closed = true;
  }
  bool welcomed = false;
  bool closed = false;
  int commands = 0;
};

struct Setup {
  rover::proto::RoverConfig config;  // deploy/config, with quick limits below
  Setup() {
    spdlog::set_level(spdlog::level::off);  // every malformed frame logs a warning
    ::signal(SIGPIPE, SIG_IGN);             // writes to a session that already closed
    const rover::Status loaded =
        rover::LoadLayeredOptions(rover::DefaultDeployDir() + "/config", {}, &config);
    if (!loaded.ok()) Fail("cannot load the deploy configuration: " + loaded.message());
    rover::proto::ServerOptions* server = config.mutable_server();
    server->set_heartbeat_period_s(1.0);
    server->set_heartbeats_until_lost(3);
    server->set_hello_timeout_s(2.0);
    server->set_max_pending_reliable(1024);
    // Small, so inputs reach the limit; the default's 16 MiB is the same code path.
    server->set_max_frame_bytes(64 << 10);
  }
};

const Setup& GetSetup() {
  static const Setup* setup = new Setup();
  return *setup;
}

std::string HelloFrame(bool request_authority) {
  rover::proto::Envelope envelope = rover::NewEnvelope();
  envelope.mutable_hello()->set_protocol_version(rover::proto::PROTOCOL_VERSION_CURRENT);
  envelope.mutable_hello()->set_client_name("session_fuzzer");
  envelope.mutable_hello()->set_request_authority(request_authority);
  return rover::EncodeFrame(envelope);
}

// Reads and drops whatever the session sends until it closes its end.
void Drain(asio::ip::tcp::socket& client, std::array<char, 4096>& buffer) {
  client.async_read_some(asio::buffer(buffer), [&client, &buffer](boost::system::error_code ec, std::size_t) {
    if (!ec) Drain(client, buffer);
  });
}

}  // namespace

// Protobuf logs every string field of invalid UTF-8 it parses; at thousands of inputs a second
// that is most of the time spent, and says nothing the checks do not.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const Setup& setup = GetSetup();
  const bool skip_hello = (data[0] & 1) != 0;
  const std::string stream = (skip_hello ? std::string() : HelloFrame((data[0] & 2) != 0)) +
                             std::string(reinterpret_cast<const char*>(data + 1), size - 1);

  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM, 0, fds) != 0) Fail("socketpair failed");
  asio::io_context io;
  asio::ip::tcp::socket server_end(io), client(io);
  server_end.assign(asio::ip::tcp::v4(), fds[0]);
  client.assign(asio::ip::tcp::v4(), fds[1]);

  CheckingHost host;
  auto session = std::make_shared<rover::Session>(std::move(server_end), setup.config.server(), 1, &host);
  session->Start();

  asio::async_write(client, asio::buffer(stream), [&client](boost::system::error_code, std::size_t) {
    boost::system::error_code ignored;
    client.shutdown(asio::ip::tcp::socket::shutdown_send, ignored);
  });
  std::array<char, 4096> buffer;
  Drain(client, buffer);

  asio::steady_timer watchdog(io);
  watchdog.expires_after(std::chrono::seconds(10));
  watchdog.async_wait([](boost::system::error_code ec) {
    if (!ec) Fail("the session did not close within 10 s of its client closing");
  });
  // Runs until the session has closed and everything it sent is read.
  while (!host.closed && io.run_one() > 0) {
  }
  watchdog.cancel();
  io.run();
  session.reset();
  return 0;
}
