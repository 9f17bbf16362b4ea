#include "common/net/dev_pki.h"

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>

#include "common/options/options_loader.h"

namespace rover {

namespace fs = std::filesystem;

std::string DevPkiDir() {
  if (const char* env = std::getenv("ROVER_PKI_DIR"); env != nullptr && *env != '\0') return env;
  return (fs::path(DefaultDeployDir()).parent_path() / "var" / "pki").lexically_normal().string();
}

namespace {

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

StatusOr<TlsFiles> ResolveTlsFiles(const TlsFiles& given, const std::string& identity, std::ostream& notice) {
  if (given.complete()) return given;
  if (!given.empty()) {
    std::string missing;
    if (given.ca_file.empty()) missing += " --ca";
    if (given.cert_file.empty()) missing += " --cert";
    if (given.key_file.empty()) missing += " --key";
    return Status::Error("TLS needs --ca, --cert and --key together; missing:" + missing);
  }
  const fs::path dir = DevPkiDir();
  TlsFiles files{(dir / "ca.crt").string(), (dir / (identity + ".crt")).string(),
                 (dir / (identity + ".key")).string()};
  std::error_code error;
  if (fs::exists(files.ca_file, error) && fs::exists(files.cert_file, error) && fs::exists(files.key_file, error)) {
    return files;
  }
  const std::string script = (fs::path(DefaultDeployDir()) / "pki" / "make-dev-pki.sh").string();
  // The script makes the PKI in a temporary folder and renames it into place, so processes that
  // start together agree on one CA.
  const std::string command = ShellQuote(script) + " " + ShellQuote(dir.string()) + " >/dev/null";
  const int code = std::system(command.c_str());
  if (code == -1 || !WIFEXITED(code) || WEXITSTATUS(code) != 0) {
    return Status::Error("no --ca/--cert/--key given and the development PKI could not be made with " + script);
  }
  if (!fs::exists(files.cert_file, error)) {
    return Status::Error("the development PKI in " + dir.string() + " has no " + identity + " certificate");
  }
  notice << "no --ca/--cert/--key given: using the development PKI in " << dir.string()
         << " (created now by deploy/pki/make-dev-pki.sh; not for a real mission)\n";
  return files;
}

}  // namespace rover
