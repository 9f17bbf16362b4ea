// The cost of TLS on the link against plain TCP, through the one transport seam (FramedChannel):
// a connection's set-up (TCP connect + TLS 1.3 handshake with client certificates, until the first
// frame comes back) and one frame's round trip, small (a command's size) and large (a stereo pair).
// Run on one core: taskset -c 0 build/bin/security_bench.
#include <condition_variable>
#include <sstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <benchmark/benchmark.h>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>

#include "common/net/dev_pki.h"
#include "common/net/framed_channel.h"
#include "common/net/tls.h"

namespace rover {
namespace {

namespace asio = boost::asio;
using asio::ip::tcp;

struct Contexts {
  std::shared_ptr<asio::ssl::context> server, client;
};

const Contexts& Tls() {
  static const Contexts contexts = [] {
    std::ostringstream notice;
    auto server_files = ResolveTlsFiles({}, "server", notice);
    auto client_files = ResolveTlsFiles({}, "commander", notice);
    if (!server_files.ok() || !client_files.ok()) std::abort();
    return Contexts{*MakeServerTlsContext(*server_files), *MakeClientTlsContext(*client_files)};
  }();
  return contexts;
}

std::string Frame(std::size_t payload) {
  std::string f(4 + payload, 'x');
  f[0] = static_cast<char>((payload >> 24) & 0xff);
  f[1] = static_cast<char>((payload >> 16) & 0xff);
  f[2] = static_cast<char>((payload >> 8) & 0xff);
  f[3] = static_cast<char>(payload & 0xff);
  return f;
}

// An echo server on loopback and a client channel to it, both on one io_context thread.
class EchoPair {
 public:
  explicit EchoPair(bool tls) : tls_(tls), work_(asio::make_work_guard(io_)),
                                acceptor_(io_, tcp::endpoint(asio::ip::address_v4::loopback(), 0)) {
    thread_ = std::thread([this] { io_.run(); });
  }
  ~EchoPair() {
    if (client_) client_->Close("done");
    if (server_) server_->Close("done");
    work_.reset();
    io_.stop();
    thread_.join();
  }
  // Connects (and handshakes) and waits until one small frame has come back.
  void Connect() {
    tcp::socket accepted(io_);
    tcp::socket socket(io_);
    socket.connect(acceptor_.local_endpoint());
    acceptor_.accept(accepted);
    ChannelOptions server_options;
    ChannelOptions client_options;
    client_options.max_frame_bytes = server_options.max_frame_bytes = 32u << 20;
    if (tls_) {
      server_options.tls = Tls().server;
      client_options.tls = Tls().client;
      client_options.tls_server = false;
      client_options.tls_host = "localhost";
    }
    server_ = std::make_shared<FramedChannel>(std::move(accepted), server_options);
    client_ = std::make_shared<FramedChannel>(std::move(socket), client_options);
    std::weak_ptr<FramedChannel> echo = server_;
    server_->Start([echo](std::string payload) {
      if (auto s = echo.lock()) s->SendReliable(std::make_shared<const std::string>(Frame(payload.size())));
    }, [](const std::string&) {});
    client_->Start([this](std::string) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++received_;
      cv_.notify_all();
    }, [](const std::string&) {});
    RoundTrip(std::make_shared<const std::string>(Frame(16)));
  }
  void RoundTrip(std::shared_ptr<const std::string> frame) {
    std::unique_lock<std::mutex> lock(mutex_);
    const std::uint64_t want = received_ + 1;
    client_->SendReliable(std::move(frame));
    cv_.wait(lock, [&] { return received_ >= want; });
  }

 private:
  bool tls_;
  asio::io_context io_;
  asio::executor_work_guard<asio::io_context::executor_type> work_;
  tcp::acceptor acceptor_;
  std::thread thread_;
  std::shared_ptr<FramedChannel> server_, client_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::uint64_t received_ = 0;
};

void BM_ConnectAndFirstFrame(benchmark::State& state) {
  const bool tls = state.range(0) != 0;
  if (tls) Tls();
  for (auto _ : state) {
    EchoPair pair(tls);
    pair.Connect();
  }
  state.SetLabel(tls ? "TLS 1.3, mutual certificates" : "plain TCP");
}
BENCHMARK(BM_ConnectAndFirstFrame)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_RoundTrip(benchmark::State& state) {
  const bool tls = state.range(0) != 0;
  const std::size_t bytes = static_cast<std::size_t>(state.range(1));
  EchoPair pair(tls);
  pair.Connect();
  auto frame = std::make_shared<const std::string>(Frame(bytes));
  for (auto _ : state) pair.RoundTrip(frame);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(2 * bytes));
  state.SetLabel(tls ? "TLS" : "plain");
}
// 64 B: a command or an ack; 128 KiB: a 256x243 stereo pair (two gray images).
BENCHMARK(BM_RoundTrip)->Args({0, 64})->Args({1, 64})->Args({0, 128 << 10})->Args({1, 128 << 10})
    ->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace rover

BENCHMARK_MAIN();
