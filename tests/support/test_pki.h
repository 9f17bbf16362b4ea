#pragma once

#include <string>

#include "common/net/tls.h"

namespace rover::testing {

// A PKI made once per test process in a temporary folder (removed at exit), so tests never
// depend on checked-in keys that expire. EC P-256, made with OpenSSL's API in a few milliseconds.
struct TestPki {
  std::string dir;
  TlsFiles server;     // CN=server, SAN localhost and 127.0.0.1
  TlsFiles commander;  // OU=commander
  TlsFiles observer;   // OU=observer
  // Refusals: a commander certificate from another CA, and one of ours that expired yesterday.
  TlsFiles foreign_commander;
  TlsFiles expired_commander;
};

const TestPki& GetTestPki();

}  // namespace rover::testing
