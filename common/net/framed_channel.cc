#include "common/net/framed_channel.h"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <chrono>
#include <utility>

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/ssl/host_name_verification.hpp>
#include <boost/asio/write.hpp>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include "common/framing/frame_codec.h"

namespace rover {

namespace asio = boost::asio;
namespace ssl = boost::asio::ssl;

namespace {

std::string NameEntry(X509_NAME* name, int nid) {
  const int index = X509_NAME_get_index_by_NID(name, nid, -1);
  if (index < 0) return "";
  const ASN1_STRING* data = X509_NAME_ENTRY_get_data(X509_NAME_get_entry(name, index));
  unsigned char* utf8 = nullptr;
  const int length = ASN1_STRING_to_UTF8(&utf8, data);
  if (length < 0) return "";
  std::string out(reinterpret_cast<char*>(utf8), static_cast<std::size_t>(length));
  OPENSSL_free(utf8);
  return out.substr(0, 128);
}

void EnableKeepalive(asio::ip::tcp::socket& socket, double idle_s) {
  if (idle_s <= 0) return;
  boost::system::error_code ec;
  socket.set_option(asio::socket_base::keep_alive(true), ec);
  const int fd = socket.native_handle();
  const int idle = std::max(1, static_cast<int>(idle_s));
  const int interval = std::max(1, idle / 3);
  const int count = 3;
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle, sizeof(idle));
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPINTVL, &interval, sizeof(interval));
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPCNT, &count, sizeof(count));
}

}  // namespace

FramedChannel::FramedChannel(asio::ip::tcp::socket socket, ChannelOptions options)
    : strand_(asio::make_strand(socket.get_executor())), options_(std::move(options)), timer_(strand_),
      bulk_timer_(strand_) {
  boost::system::error_code ec;
  const auto endpoint = socket.remote_endpoint(ec);
  remote_endpoint_ = ec ? "unknown" : endpoint.address().to_string() + ":" +
                                          std::to_string(endpoint.port());
  socket.set_option(asio::ip::tcp::no_delay(true), ec);
  EnableKeepalive(socket, options_.keepalive_idle_s);
  if (options_.tls) {
    tls_.emplace(std::move(socket), *options_.tls);
    if (!options_.tls_server && !options_.tls_host.empty()) {
      // SNI, and the name the server's certificate must carry (its subjectAltName).
      SSL_set_tlsext_host_name(tls_->native_handle(), options_.tls_host.c_str());
      tls_->set_verify_callback(ssl::host_name_verification(options_.tls_host));
    }
  } else {
    plain_.emplace(std::move(socket));
  }
}

FramedChannel::~FramedChannel() {
  // A channel dropped without closing (its io_context stopped) must not keep a slot from the rest.
  if (bulk_slot_) options_.bulk_gate->Release();
}

void FramedChannel::Start(FrameHandler on_frame, CloseHandler on_close,
                          OversizeHandler on_oversize) {
  asio::post(strand_, [self = shared_from_this(), on_frame = std::move(on_frame),
                           on_close = std::move(on_close),
                           on_oversize = std::move(on_oversize)]() mutable {
    self->on_frame_ = std::move(on_frame);
    self->on_close_ = std::move(on_close);
    self->on_oversize_ = std::move(on_oversize);
    if (self->closed_) return;
    if (self->tls_) {
      self->Handshake();
    } else {
      self->ready_ = true;
      self->ReadHeader();
      if (!self->writing_) self->WriteNext();
    }
  });
}

void FramedChannel::ArmTimer(double seconds, std::string reason) {
  const std::uint64_t generation = ++timer_generation_;
  if (seconds <= 0) {
    timer_.cancel();
    return;
  }
  timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(seconds)));
  timer_.async_wait(asio::bind_executor(
      strand_, [self = shared_from_this(), generation, reason = std::move(reason)](boost::system::error_code ec) {
        if (ec || generation != self->timer_generation_) return;
        self->Shutdown(reason);
      }));
}

void FramedChannel::Handshake() {
  ArmTimer(options_.handshake_timeout_s,
           "TLS handshake not finished within " + std::to_string(options_.handshake_timeout_s) + " s");
  tls_->async_handshake(
      options_.tls_server ? ssl::stream_base::server : ssl::stream_base::client,
      asio::bind_executor(strand_, [self = shared_from_this()](boost::system::error_code ec) {
        ++self->timer_generation_;
        self->timer_.cancel();
        if (self->closed_) return;
        if (ec) {
          std::string why = DescribeTlsError(ec);
          const long verify = SSL_get_verify_result(self->tls_->native_handle());
          if (verify != X509_V_OK) why += " (" + std::string(X509_verify_cert_error_string(verify)) + ")";
          self->Shutdown("TLS handshake failed: " + why);
          return;
        }
        self->peer_.tls = true;
        if (X509* cert = SSL_get1_peer_certificate(self->tls_->native_handle())) {
          X509_NAME* subject = X509_get_subject_name(cert);
          self->peer_.common_name = NameEntry(subject, NID_commonName);
          self->peer_.organizational_unit = NameEntry(subject, NID_organizationalUnitName);
          X509_free(cert);
        }
        self->ready_ = true;
        self->ReadHeader();
        if (!self->writing_) self->WriteNext();
      }));
}

void FramedChannel::ReadHeader() {
  if (closed_) return;
  auto handler = asio::bind_executor(strand_, [self = shared_from_this()](boost::system::error_code ec,
                                                                          std::size_t) {
    if (ec) {
      self->Shutdown(ec == asio::error::eof || ec == ssl::error::stream_truncated
                         ? "peer closed the connection"
                         : "read failed: " + DescribeTlsError(ec));
      return;
    }
    const std::uint32_t length = DecodeFrameLength(self->header_);
    if (length > self->options_.max_frame_bytes) {
      const std::string reason = "frame of " + std::to_string(length) + " bytes exceeds the limit of " +
                                 std::to_string(self->options_.max_frame_bytes);
      if (self->on_oversize_) {
        self->on_oversize_(reason);
      } else {
        self->Shutdown(reason);
      }
      return;
    }
    self->ReadBody(length);
  });
  if (tls_) {
    asio::async_read(*tls_, asio::buffer(header_, sizeof(header_)), std::move(handler));
  } else {
    asio::async_read(*plain_, asio::buffer(header_, sizeof(header_)), std::move(handler));
  }
}

void FramedChannel::ReadBody(std::uint32_t length) {
  body_.resize(length);
  auto handler = asio::bind_executor(strand_, [self = shared_from_this()](boost::system::error_code ec,
                                                                          std::size_t) {
    if (ec) {
      self->Shutdown("read failed mid-frame: " + DescribeTlsError(ec));
      return;
    }
    std::string payload;
    payload.swap(self->body_);
    if (self->on_frame_) self->on_frame_(std::move(payload));
    self->ReadHeader();
  });
  if (tls_) {
    asio::async_read(*tls_, asio::buffer(body_.data(), body_.size()), std::move(handler));
  } else {
    asio::async_read(*plain_, asio::buffer(body_.data(), body_.size()), std::move(handler));
  }
}

void FramedChannel::SetMaxFrameBytes(std::uint32_t max_frame_bytes) {
  asio::dispatch(strand_, [self = shared_from_this(), max_frame_bytes] {
    self->options_.max_frame_bytes = max_frame_bytes;
  });
}

void FramedChannel::SendReliable(std::shared_ptr<const std::string> frame) {
  asio::post(strand_, [self = shared_from_this(), frame = std::move(frame)]() mutable {
    if (self->closed_ || self->close_after_flush_) return;
    if (self->reliable_.size() >= self->options_.max_pending_reliable ||
        self->reliable_bytes_ + frame->size() > self->options_.max_pending_reliable_bytes) {
      self->Shutdown("peer too slow: " + std::to_string(self->reliable_.size()) + " reliable frames (" +
                     std::to_string(self->reliable_bytes_) + " bytes) unread");
      return;
    }
    self->reliable_bytes_ += frame->size();
    self->reliable_.push_back(std::move(frame));
    if (!self->writing_) self->WriteNext();
  });
}

void FramedChannel::SendLatest(int lane, std::shared_ptr<const std::string> frame) {
  asio::post(strand_, [self = shared_from_this(), lane, frame = std::move(frame)]() mutable {
    if (self->closed_ || self->close_after_flush_) return;
    self->latest_[lane] = std::move(frame);
    if (!self->writing_) self->WriteNext();
  });
}

void FramedChannel::WriteNext() {
  if (closed_ || !ready_) return;
  if (!reliable_.empty()) {
    writing_ = std::move(reliable_.front());
    reliable_.pop_front();
    reliable_bytes_ -= writing_->size();
  } else if (!latest_.empty() && !close_after_flush_) {
    // A small frame goes at once; a bulk one only with a slot of the gate.
    auto pick = latest_.begin();
    while (pick != latest_.end() && IsBulk(*pick->second) && !bulk_slot_) ++pick;
    if (pick == latest_.end()) {
      if (!RequestBulkSlot()) {
        writing_.reset();  // granted later; reliable frames go meanwhile
        return;
      }
      pick = latest_.begin();
    }
    writing_ = std::move(pick->second);
    writing_bulk_ = IsBulk(*writing_);
    latest_.erase(pick);
  } else {
    writing_.reset();
    if (close_after_flush_) Shutdown(close_reason_);
    return;
  }
  ArmTimer(options_.write_timeout_s, "write timed out after " + std::to_string(options_.write_timeout_s) +
                                         " s: the peer stopped reading");
  auto handler = asio::bind_executor(strand_, [self = shared_from_this()](boost::system::error_code ec,
                                                                          std::size_t) {
    ++self->timer_generation_;
    self->timer_.cancel();
    if (self->writing_bulk_) {
      self->writing_bulk_ = false;
      self->ReleaseBulkSlot();
    }
    if (ec) {
      self->Shutdown("write failed: " + DescribeTlsError(ec));
      return;
    }
    self->WriteNext();
  });
  if (tls_) {
    asio::async_write(*tls_, asio::buffer(*writing_), std::move(handler));
  } else {
    asio::async_write(*plain_, asio::buffer(*writing_), std::move(handler));
  }
}

bool FramedChannel::RequestBulkSlot() {
  if (bulk_slot_) return true;
  if (bulk_waiting_) return false;
  std::weak_ptr<FramedChannel> weak = shared_from_this();
  const bool now = options_.bulk_gate->Acquire([weak] {
    auto self = weak.lock();
    if (!self) return false;
    asio::post(self->strand_, [self] {
      self->bulk_waiting_ = false;
      self->HoldBulkSlot();
      if (self->closed_) {
        self->ReleaseBulkSlot();
      } else if (!self->writing_) {
        self->WriteNext();
      }
    });
    return true;
  });
  if (now) {
    HoldBulkSlot();
  } else {
    bulk_waiting_ = true;
  }
  return now;
}

void FramedChannel::HoldBulkSlot() {
  bulk_slot_ = true;
  const std::uint64_t generation = ++bulk_generation_;
  if (options_.bulk_slot_s <= 0) return;
  bulk_timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(options_.bulk_slot_s)));
  bulk_timer_.async_wait(asio::bind_executor(
      strand_, [self = shared_from_this(), generation](boost::system::error_code ec) {
        if (ec || generation != self->bulk_generation_) return;
        self->ReleaseBulkSlot();  // the write goes on without it
      }));
}

void FramedChannel::ReleaseBulkSlot() {
  if (!bulk_slot_) return;
  bulk_slot_ = false;
  ++bulk_generation_;
  bulk_timer_.cancel();
  options_.bulk_gate->Release();
}

void FramedChannel::CloseAfterFlush(std::string reason) {
  asio::post(strand_, [self = shared_from_this(), reason = std::move(reason)]() mutable {
    if (self->closed_ || self->close_after_flush_) return;
    self->close_after_flush_ = true;
    self->close_reason_ = std::move(reason);
    if (!self->writing_) {
      if (self->ready_) {
        self->WriteNext();
      } else {
        self->Shutdown(self->close_reason_);  // nothing can be written before the handshake
      }
    }
  });
}

void FramedChannel::Close(std::string reason) {
  asio::post(strand_, [self = shared_from_this(), reason = std::move(reason)] {
    self->Shutdown(reason);
  });
}

void FramedChannel::Shutdown(const std::string& reason) {
  if (closed_) return;
  closed_ = true;
  ++timer_generation_;
  timer_.cancel();
  ReleaseBulkSlot();
  boost::system::error_code ignored;
  Socket().shutdown(asio::ip::tcp::socket::shutdown_both, ignored);
  Socket().close(ignored);
  reliable_.clear();
  reliable_bytes_ = 0;
  latest_.clear();
  if (on_close_) {
    CloseHandler handler = std::move(on_close_);
    on_close_ = nullptr;
    on_frame_ = nullptr;
    on_oversize_ = nullptr;
    handler(reason);
  }
}

}  // namespace rover
