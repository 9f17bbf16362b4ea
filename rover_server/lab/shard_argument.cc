#include "rover_server/lab/shard_argument.h"

#include <cstdio>

namespace rover {

StatusOr<Shard> ParseShard(const std::string& text) {
  Shard shard;
  if (text.empty()) return shard;
  int k = 0, n = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%d/%d%c", &k, &n, &tail) != 2 || n < 1 || k < 1 || k > n) {
    return Status::Error("--shard must be K/N with 1 <= K <= N, e.g. 2/4 (got '" + text + "')");
  }
  shard.index = k - 1;
  shard.count = n;
  return shard;
}

}  // namespace rover
