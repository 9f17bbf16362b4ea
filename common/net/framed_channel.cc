#include "common/net/framed_channel.h"

#include <utility>

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>

#include "common/framing/frame_codec.h"

namespace rover {

namespace asio = boost::asio;

FramedChannel::FramedChannel(asio::ip::tcp::socket socket, ChannelOptions options)
    : socket_(std::move(socket)), strand_(asio::make_strand(socket_.get_executor())),
      options_(options) {
  boost::system::error_code ec;
  const auto endpoint = socket_.remote_endpoint(ec);
  remote_endpoint_ = ec ? "unknown" : endpoint.address().to_string() + ":" +
                                          std::to_string(endpoint.port());
  socket_.set_option(asio::ip::tcp::no_delay(true), ec);
}

void FramedChannel::Start(FrameHandler on_frame, CloseHandler on_close,
                          OversizeHandler on_oversize) {
  asio::post(strand_, [self = shared_from_this(), on_frame = std::move(on_frame),
                           on_close = std::move(on_close),
                           on_oversize = std::move(on_oversize)]() mutable {
    self->on_frame_ = std::move(on_frame);
    self->on_close_ = std::move(on_close);
    self->on_oversize_ = std::move(on_oversize);
    self->ReadHeader();
  });
}

void FramedChannel::ReadHeader() {
  if (closed_) return;
  asio::async_read(socket_, asio::buffer(header_, sizeof(header_)),
                   asio::bind_executor(strand_, [self = shared_from_this()](
                                                    boost::system::error_code ec, std::size_t) {
                     if (ec) {
                       self->Shutdown(ec == asio::error::eof ? "peer closed the connection"
                                                             : "read failed: " + ec.message());
                       return;
                     }
                     const std::uint32_t length = DecodeFrameLength(self->header_);
                     if (length > self->options_.max_frame_bytes) {
                       const std::string reason =
                           "frame of " + std::to_string(length) + " bytes exceeds the limit of " +
                           std::to_string(self->options_.max_frame_bytes);
                       if (self->on_oversize_) {
                         self->on_oversize_(reason);
                       } else {
                         self->Shutdown(reason);
                       }
                       return;
                     }
                     self->ReadBody(length);
                   }));
}

void FramedChannel::ReadBody(std::uint32_t length) {
  body_.resize(length);
  asio::async_read(socket_, asio::buffer(body_.data(), body_.size()),
                   asio::bind_executor(strand_, [self = shared_from_this()](
                                                    boost::system::error_code ec, std::size_t) {
                     if (ec) {
                       self->Shutdown("read failed mid-frame: " + ec.message());
                       return;
                     }
                     std::string payload;
                     payload.swap(self->body_);
                     if (self->on_frame_) self->on_frame_(std::move(payload));
                     self->ReadHeader();
                   }));
}

void FramedChannel::SendReliable(std::shared_ptr<const std::string> frame) {
  asio::post(strand_, [self = shared_from_this(), frame = std::move(frame)]() mutable {
    if (self->closed_ || self->close_after_flush_) return;
    if (self->reliable_.size() >= self->options_.max_pending_reliable) {
      self->Shutdown("peer too slow: " + std::to_string(self->reliable_.size()) +
                     " reliable frames unread");
      return;
    }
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
  if (closed_) return;
  if (!reliable_.empty()) {
    writing_ = std::move(reliable_.front());
    reliable_.pop_front();
  } else if (!latest_.empty() && !close_after_flush_) {
    writing_ = std::move(latest_.begin()->second);
    latest_.erase(latest_.begin());
  } else {
    writing_.reset();
    if (close_after_flush_) Shutdown(close_reason_);
    return;
  }
  asio::async_write(socket_, asio::buffer(*writing_),
                    asio::bind_executor(strand_, [self = shared_from_this()](
                                                     boost::system::error_code ec, std::size_t) {
                      if (ec) {
                        self->Shutdown("write failed: " + ec.message());
                        return;
                      }
                      self->WriteNext();
                    }));
}

void FramedChannel::CloseAfterFlush(std::string reason) {
  asio::post(strand_, [self = shared_from_this(), reason = std::move(reason)]() mutable {
    if (self->closed_ || self->close_after_flush_) return;
    self->close_after_flush_ = true;
    self->close_reason_ = std::move(reason);
    if (!self->writing_) self->WriteNext();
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
  boost::system::error_code ignored;
  socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ignored);
  socket_.close(ignored);
  reliable_.clear();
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
