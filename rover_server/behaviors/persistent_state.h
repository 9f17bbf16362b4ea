#pragma once

#include <optional>
#include <string>

#include "common/status/status.h"

namespace rover {

// What the rover keeps across a restart of its server, by key (the mission archive's state table
// implements it; the autonomy knows only this).
class PersistentStateInterface {
 public:
  virtual ~PersistentStateInterface() = default;
  // The bytes saved under `key` by this run or, when it started from one, by the run before it.
  virtual std::optional<std::string> Load(const std::string& key) = 0;
  // Durable once it returns OK.
  virtual Status Save(const std::string& key, const std::string& bytes) = 0;
};

}  // namespace rover
