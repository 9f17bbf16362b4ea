#include "common/net/tls.h"

#include <fstream>

#include <boost/asio/ssl/error.hpp>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

namespace rover {

namespace ssl = boost::asio::ssl;

std::string PeerIdentity::Describe() const {
  if (!tls) return "plain TCP";
  return "CN=" + common_name + (organizational_unit.empty() ? "" : ", OU=" + organizational_unit);
}

namespace {

Status Readable(const std::string& what, const std::string& path) {
  if (path.empty()) return Status::Error("no " + what + " file given");
  std::ifstream in(path);
  if (!in) return Status::Error("cannot read the " + what + " file " + path);
  return Status::Ok();
}

StatusOr<std::shared_ptr<ssl::context>> MakeContext(const TlsFiles& files, bool server) {
  if (Status s = Readable("CA", files.ca_file); !s.ok()) return s;
  // A client without a certificate of its own is possible (the server refuses it: that is the
  // point of testing it); a server always has one.
  const bool own_identity = server || !files.cert_file.empty() || !files.key_file.empty();
  if (own_identity) {
    if (Status s = Readable("certificate", files.cert_file); !s.ok()) return s;
    if (Status s = Readable("key", files.key_file); !s.ok()) return s;
  }
  auto context = std::make_shared<ssl::context>(server ? ssl::context::tls_server : ssl::context::tls_client);
  SSL_CTX* native = context->native_handle();
  // TLS 1.3 only: its handshake encrypts the certificates, and nothing older needs to be spoken.
  SSL_CTX_set_min_proto_version(native, TLS1_3_VERSION);
  SSL_CTX_set_max_proto_version(native, TLS1_3_VERSION);
  // No session is ever resumed (every client connects once and stays): the two session tickets a
  // TLS 1.3 server sends by default would be a write and work on both sides for nothing.
  if (server) SSL_CTX_set_num_tickets(native, 0);
  boost::system::error_code ec;
  context->load_verify_file(files.ca_file, ec);
  if (ec) return Status::Error("cannot load the CA " + files.ca_file + ": " + DescribeTlsError(ec));
  if (own_identity) {
    context->use_certificate_chain_file(files.cert_file, ec);
    if (ec) return Status::Error("cannot load the certificate " + files.cert_file + ": " + DescribeTlsError(ec));
    context->use_private_key_file(files.key_file, ssl::context::pem, ec);
    if (ec) return Status::Error("cannot load the key " + files.key_file + ": " + DescribeTlsError(ec));
    if (SSL_CTX_check_private_key(native) != 1) {
      return Status::Error("the key " + files.key_file + " does not belong to the certificate " + files.cert_file);
    }
  }
  context->set_verify_mode(ssl::verify_peer | (server ? ssl::verify_fail_if_no_peer_cert : 0), ec);
  if (ec) return Status::Error("cannot require peer certificates: " + DescribeTlsError(ec));
  return context;
}

}  // namespace

StatusOr<std::shared_ptr<ssl::context>> MakeServerTlsContext(const TlsFiles& files) {
  return MakeContext(files, /*server=*/true);
}

StatusOr<std::shared_ptr<ssl::context>> MakeClientTlsContext(const TlsFiles& files) {
  return MakeContext(files, /*server=*/false);
}

std::string DescribeTlsError(const boost::system::error_code& ec) {
  if (ec.category() == boost::asio::error::get_ssl_category()) {
    const char* reason = ERR_reason_error_string(static_cast<unsigned long>(ec.value()));
    if (reason) return reason;
  }
  if (ec == ssl::error::stream_truncated) return "the peer closed the connection during the TLS exchange";
  return ec.message();
}

}  // namespace rover
