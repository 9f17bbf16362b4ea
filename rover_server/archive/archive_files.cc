#include "rover_server/archive/archive_files.h"

#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <utility>
#include <vector>

namespace rover {

namespace fs = std::filesystem;

StatusOr<std::string> NewArchivePath(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    return Status::Error(dir + ": cannot create the archive folder: " + (ec ? ec.message() : "not a folder"));
  }
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y%m%dT%H%M%SZ", &utc);
  const std::string base = (fs::path(dir) / (std::string("mission-") + stamp)).string();
  std::string path = base + kArchiveExtension;
  for (int n = 2; fs::exists(path, ec); ++n) path = base + "-" + std::to_string(n) + kArchiveExtension;
  return path;
}

std::optional<std::string> PreviousArchive(const std::string& dir, const std::string& except) {
  std::error_code ec;
  std::vector<fs::path> found;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    if (p.extension() != kArchiveExtension || !it->is_regular_file(ec)) continue;
    if (!except.empty() && fs::equivalent(p, except, ec)) continue;
    found.push_back(p);
  }
  if (found.empty()) return std::nullopt;
  // Names carry the start time, then "-N" for a second run in the same second: order by both.
  auto key = [](const fs::path& p) {
    const std::string stem = p.stem().string();
    const std::size_t dash = stem.find('-', sizeof("mission-") - 1);
    const std::string stamp = stem.substr(0, dash);
    const long n = dash == std::string::npos ? 1 : std::strtol(stem.c_str() + dash + 1, nullptr, 10);
    return std::make_pair(stamp, n);
  };
  auto newest = found.front();
  for (const fs::path& p : found) {
    if (key(p) > key(newest)) newest = p;
  }
  return newest.string();
}

}  // namespace rover
