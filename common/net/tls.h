#pragma once

#include <memory>
#include <string>

#include <boost/asio/ssl/context.hpp>
#include <boost/system/error_code.hpp>

#include "common/status/status.h"

namespace rover {

// PEM files of one side of a mutually authenticated TLS link: the mission's CA (what the peer's
// certificate must chain to) and this side's own certificate and private key.
struct TlsFiles {
  std::string ca_file;
  std::string cert_file;
  std::string key_file;
  bool empty() const { return ca_file.empty() && cert_file.empty() && key_file.empty(); }
  bool complete() const { return !ca_file.empty() && !cert_file.empty() && !key_file.empty(); }
};

// Who is at the other end, as its verified certificate says. Empty on a plain-TCP channel.
struct PeerIdentity {
  bool tls = false;
  std::string common_name;          // subject CN
  std::string organizational_unit;  // subject OU: the dev PKI puts the role here
  std::string Describe() const;     // "CN=commander, OU=commander" or "plain TCP"
};

// TLS 1.3 only, peer certificate required and verified against the CA on both sides. The server's
// context refuses a client without a certificate; the client's checks the server's name.
StatusOr<std::shared_ptr<boost::asio::ssl::context>> MakeServerTlsContext(const TlsFiles& files);
StatusOr<std::shared_ptr<boost::asio::ssl::context>> MakeClientTlsContext(const TlsFiles& files);

// One line for people from an OpenSSL error: the library's reason, e.g. "certificate has expired"
// or "tlsv1 alert unknown ca", without the category noise.
std::string DescribeTlsError(const boost::system::error_code& ec);

}  // namespace rover
