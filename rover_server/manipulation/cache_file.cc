#include "rover_server/manipulation/cache_file.h"

#include <array>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <fcntl.h>
#include <unistd.h>

namespace rover {
namespace {

constexpr char kMagic[8] = {'L', 'S', 'R', 'C', 'A', 'C', 'H', 'E'};
constexpr std::size_t kHeaderBytes = 8 + 4 + 8 + 4;

std::uint32_t Crc32(const std::string& data) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char byte : data) c = table[(c ^ byte) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

template <typename T>
void PutLittle(std::string* out, T value) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xFF));
}

template <typename T>
T GetLittle(const std::string& in, std::size_t at) {
  T value = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) value |= static_cast<T>(static_cast<unsigned char>(in[at + i])) << (8 * i);
  return value;
}

Status WriteAllAndSync(const std::string& path, const std::string& bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Status::Error("cannot write " + path + ": " + std::strerror(errno));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      return Status::Error("cannot write " + path + ": " + why);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return Status::Error("cannot flush " + path + " to the disk: " + why);
  }
  if (::close(fd) != 0) return Status::Error("cannot close " + path + ": " + std::strerror(errno));
  return Status::Ok();
}

}  // namespace

Status WriteCacheFile(const std::string& path, const proto::SampleCacheRecord& record) {
  std::string payload;
  if (!record.SerializeToString(&payload)) return Status::Error("cannot encode the cache record");
  std::string bytes(kMagic, sizeof(kMagic));
  PutLittle<std::uint32_t>(&bytes, kCacheFileVersion);
  PutLittle<std::uint64_t>(&bytes, payload.size());
  PutLittle<std::uint32_t>(&bytes, Crc32(payload));
  bytes += payload;
  const std::string temp = path + ".tmp";
  if (Status s = WriteAllAndSync(temp, bytes); !s.ok()) return s;
  std::error_code error;
  std::filesystem::rename(temp, path, error);
  if (error) return Status::Error("cannot replace " + path + " with " + temp + ": " + error.message());
  // The rename itself must reach the disk: flush the directory.
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
  return Status::Ok();
}

StatusOr<proto::SampleCacheRecord> ReadCacheFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::error_code error;
    if (!std::filesystem::exists(path, error)) return Status::Error("the cache record " + path + " is missing");
    return Status::Error("cannot read the cache record " + path);
  }
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    return Status::Error("the cache record " + path + " is not a cache file (no LSRCACHE header)");
  }
  if (bytes.size() < kHeaderBytes) {
    return Status::Error("the cache record " + path + " is truncated: " + std::to_string(bytes.size()) +
                         " bytes, shorter than its header");
  }
  const std::uint32_t version = GetLittle<std::uint32_t>(bytes, 8);
  if (version != kCacheFileVersion) {
    return Status::Error("the cache record " + path + " is format version " + std::to_string(version) +
                         "; this server reads version " + std::to_string(kCacheFileVersion));
  }
  const std::uint64_t length = GetLittle<std::uint64_t>(bytes, 12);
  if (bytes.size() - kHeaderBytes != length) {
    return Status::Error("the cache record " + path + " is truncated: " + std::to_string(bytes.size() - kHeaderBytes) +
                         " of " + std::to_string(length) + " payload bytes");
  }
  const std::string payload = bytes.substr(kHeaderBytes);
  if (Crc32(payload) != GetLittle<std::uint32_t>(bytes, 20)) {
    return Status::Error("the cache record " + path + " is corrupted (its checksum does not match)");
  }
  proto::SampleCacheRecord record;
  if (!record.ParseFromString(payload)) return Status::Error("the cache record " + path + " does not decode");
  return record;
}

StatusOr<proto::SampleCacheRecord> OpenCacheFile(const std::string& path, bool create_if_missing, double volume_m3) {
  std::error_code error;
  if (!std::filesystem::exists(path, error) && !error) {
    if (!create_if_missing) return Status::Error("the cache record " + path + " is missing");
    proto::SampleCacheRecord empty;
    empty.set_volume_m3(volume_m3);
    if (Status s = WriteCacheFile(path, empty); !s.ok()) return s;
    return empty;
  }
  StatusOr<proto::SampleCacheRecord> record = ReadCacheFile(path);
  if (record.ok()) return record;
  std::string aside;
  for (int n = 1; n < 10000; ++n) {
    aside = path + ".bad-" + std::to_string(n);
    if (!std::filesystem::exists(aside, error)) break;
  }
  std::filesystem::rename(path, aside, error);
  if (error) {
    return Status::Error(record.status().message() + "; it could not be moved aside (" + error.message() +
                         ") and is left where it is");
  }
  return Status::Error(record.status().message() + "; it is kept as " + aside + ": put a good record back at " +
                       path + ", or restart to begin a new, empty one");
}

}  // namespace rover
