#include "tests/support/test_pki.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <stdexcept>

#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

namespace rover::testing {
namespace {

namespace fs = std::filesystem;

// Owns its key and certificate: the PKI is made once per test process, and a sanitizer run
// reports whatever it leaves behind.
struct Identity {
  std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)> key{nullptr, EVP_PKEY_free};
  std::unique_ptr<X509, decltype(&X509_free)> cert{nullptr, X509_free};
};

void Check(bool ok, const char* what) {
  if (!ok) throw std::runtime_error(std::string("test PKI: ") + what);
}

void AddExtension(X509* cert, X509* issuer, int nid, const std::string& value) {
  X509V3_CTX context;
  X509V3_set_ctx_nodb(&context);
  X509V3_set_ctx(&context, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &context, nid, value.c_str());
  Check(ext != nullptr, "extension");
  X509_add_ext(cert, ext, -1);
  X509_EXTENSION_free(ext);
}

// A certificate for `cn`/`ou` signed by `issuer` (itself when null), valid from not_before_s to
// not_after_s seconds from now.
Identity Make(const std::string& cn, const std::string& ou, const Identity* issuer, long not_before_s,
              long not_after_s, bool server) {
  static long serial = 1;
  Identity id;
  id.key.reset(EVP_PKEY_Q_keygen(nullptr, nullptr, "EC", "P-256"));
  Check(id.key.get() != nullptr, "key");
  id.cert.reset(X509_new());
  X509_set_version(id.cert.get(), 2);
  ASN1_INTEGER_set(X509_get_serialNumber(id.cert.get()), serial++);
  X509_gmtime_adj(X509_getm_notBefore(id.cert.get()), not_before_s);
  X509_gmtime_adj(X509_getm_notAfter(id.cert.get()), not_after_s);
  X509_set_pubkey(id.cert.get(), id.key.get());
  X509_NAME* name = X509_get_subject_name(id.cert.get());
  X509_NAME_add_entry_by_txt(name, "O", MBSTRING_ASC, reinterpret_cast<const unsigned char*>("LSR rover (test)"), -1, -1, 0);
  if (!ou.empty()) {
    X509_NAME_add_entry_by_txt(name, "OU", MBSTRING_ASC, reinterpret_cast<const unsigned char*>(ou.c_str()), -1, -1, 0);
  }
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC, reinterpret_cast<const unsigned char*>(cn.c_str()), -1, -1, 0);
  X509* issuer_cert = issuer ? issuer->cert.get() : id.cert.get();
  X509_set_issuer_name(id.cert.get(), X509_get_subject_name(issuer_cert));
  if (!issuer) {
    AddExtension(id.cert.get(), issuer_cert, NID_basic_constraints, "critical,CA:TRUE");
    AddExtension(id.cert.get(), issuer_cert, NID_key_usage, "critical,keyCertSign,cRLSign");
  } else {
    AddExtension(id.cert.get(), issuer_cert, NID_basic_constraints, "critical,CA:FALSE");
    AddExtension(id.cert.get(), issuer_cert, NID_ext_key_usage, server ? "serverAuth" : "clientAuth");
    if (server) AddExtension(id.cert.get(), issuer_cert, NID_subject_alt_name, "DNS:localhost,IP:127.0.0.1,IP:::1");
  }
  Check(X509_sign(id.cert.get(), issuer ? issuer->key.get() : id.key.get(), EVP_sha256()) > 0, "sign");
  return id;
}

void Write(const Identity& id, const fs::path& stem) {
  FILE* cert = std::fopen((stem.string() + ".crt").c_str(), "w");
  Check(cert && PEM_write_X509(cert, id.cert.get()) == 1, "write certificate");
  std::fclose(cert);
  FILE* key = std::fopen((stem.string() + ".key").c_str(), "w");
  Check(key && PEM_write_PrivateKey(key, id.key.get(), nullptr, nullptr, 0, nullptr, nullptr) == 1, "write key");
  std::fclose(key);
}

TlsFiles Files(const fs::path& dir, const std::string& ca, const std::string& name) {
  return {(dir / (ca + ".crt")).string(), (dir / (name + ".crt")).string(), (dir / (name + ".key")).string()};
}

std::string g_dir;
void RemoveDir() {
  std::error_code ignored;
  if (!g_dir.empty()) fs::remove_all(g_dir, ignored);
}

TestPki MakePki() {
  std::string pattern = (fs::temp_directory_path() / "rover-test-pki.XXXXXX").string();
  Check(mkdtemp(pattern.data()) != nullptr, "temporary folder");
  const fs::path dir = pattern;
  g_dir = dir.string();
  std::atexit(RemoveDir);
  constexpr long kDay = 24 * 3600;
  const Identity ca = Make("LSR test CA", "", nullptr, -kDay, 30 * kDay, false);
  const Identity other_ca = Make("Another CA", "", nullptr, -kDay, 30 * kDay, false);
  Write(ca, dir / "ca");
  Write(other_ca, dir / "other_ca");
  Write(Make("server", "server", &ca, -kDay, 30 * kDay, true), dir / "server");
  Write(Make("commander", "commander", &ca, -kDay, 30 * kDay, false), dir / "commander");
  Write(Make("observer", "observer", &ca, -kDay, 30 * kDay, false), dir / "observer");
  Write(Make("commander", "commander", &other_ca, -kDay, 30 * kDay, false), dir / "foreign_commander");
  Write(Make("commander", "commander", &ca, -3 * kDay, -kDay, false), dir / "expired_commander");
  TestPki pki;
  pki.dir = dir.string();
  pki.server = Files(dir, "ca", "server");
  pki.commander = Files(dir, "ca", "commander");
  pki.observer = Files(dir, "ca", "observer");
  // Its own CA file: the foreign client trusts the server's CA (it gets as far as it can).
  pki.foreign_commander = Files(dir, "ca", "foreign_commander");
  pki.expired_commander = Files(dir, "ca", "expired_commander");
  return pki;
}

}  // namespace

const TestPki& GetTestPki() {
  static const TestPki pki = MakePki();
  return pki;
}

}  // namespace rover::testing
