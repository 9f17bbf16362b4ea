#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace rover::fuzz {

// The readers under test take a path, as their callers do; this writes one input to a file of this
// process's own (under $TMPDIR, else /tmp), overwritten on every call, and returns its path.
// `suffix` keeps the extension a reader may look at (".yml", ".ply").
std::string WriteInputFile(const std::uint8_t* data, std::size_t size, const std::string& suffix);

}  // namespace rover::fuzz
