#pragma once

#include <string>

namespace rover {

// `text` as a JSON string literal, quotes included: quotes, backslashes and control characters
// escaped, for the tools' --json lines.
std::string JsonString(const std::string& text);

}  // namespace rover
