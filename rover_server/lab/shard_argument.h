#pragma once

#include <string>

#include "common/status/status.h"

namespace rover {

// --shard K/N for the evaluations: run only the items i (0-based) with i % N == K - 1, so N
// processes with K = 1..N (GNU parallel's {#}, a Slurm array's 1..N) cover a sweep exactly once.
struct Shard {
  int index = 0;  // K - 1
  int count = 1;  // N
  bool Takes(int item) const { return item % count == index; }
};

// "" is the whole sweep; otherwise K/N with 1 <= K <= N.
StatusOr<Shard> ParseShard(const std::string& text);

}  // namespace rover
