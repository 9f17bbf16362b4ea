#pragma once

#include <ostream>
#include <string>

#include "common/net/tls.h"
#include "common/status/status.h"

namespace rover {

// The development PKI: var/pki/ beside deploy/ (or $ROVER_PKI_DIR), made by
// deploy/pki/make-dev-pki.sh with a CA, a server and two client identities.
std::string DevPkiDir();

// The TLS files a binary runs with. All three given: those (each must be readable). None given:
// `identity`'s files in the development PKI ("server", "commander" or "observer"), which is made
// first when it does not exist yet, with one line on `notice` that says so. Some but not all
// given: an error naming what is missing.
StatusOr<TlsFiles> ResolveTlsFiles(const TlsFiles& given, const std::string& identity, std::ostream& notice);

}  // namespace rover
