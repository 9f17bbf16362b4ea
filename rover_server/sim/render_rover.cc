#include "rover_server/sim/render_rover.h"

#include <algorithm>
#include <cmath>

#include "rover_server/sim/rover_body.h"

namespace rover {
namespace render {

std::array<RoverPart, 7> RoverParts() {
  std::array<RoverPart, 7> parts{};
  parts[0] = {{-0.5f * static_cast<float>(lsr::kBodyLengthM), -0.5f * static_cast<float>(lsr::kBodyWidthM),
               static_cast<float>(lsr::kBodyBottomZM)},
              {0.5f * static_cast<float>(lsr::kBodyLengthM), 0.5f * static_cast<float>(lsr::kBodyWidthM),
               static_cast<float>(lsr::kBodyTopZM)},
              0.12f,
              true};
  int k = 1;
  for (double x : lsr::kWheelXM) {
    for (double side : {0.5, -0.5}) {
      const float cy = static_cast<float>(side * lsr::kTrackWidthM);
      const float r = static_cast<float>(lsr::kWheelRadiusM), w = static_cast<float>(0.5 * lsr::kWheelWidthM);
      parts[k++] = {
          {static_cast<float>(x) - r, cy - w, 0.0f}, {static_cast<float>(x) + r, cy + w, 2.0f * r}, 0.07f, false};
    }
  }
  return parts;
}

float RoverPartAlbedo(const RoverPart& part, V3 n, V3 q, float footprint_m) {
  float albedo = part.albedo;
  if (part.has_cross && n.z > 0.5f) {
    const float half_len = 0.5f * static_cast<float>(lsr::kCrossBarLengthM);
    const float half_w = 0.5f * static_cast<float>(lsr::kCrossBarWidthM);
    auto bar = [&](float along, float across) {
      return Smoothstep(half_len + 0.5f * footprint_m, half_len - 0.5f * footprint_m, std::abs(along)) *
             Smoothstep(half_w + 0.5f * footprint_m, half_w - 0.5f * footprint_m, std::abs(across));
    };
    const float cross = std::max(bar(q.x, q.y), bar(q.y, q.x));
    albedo += (0.92f - albedo) * cross;
  }
  return albedo;
}

}  // namespace render
}  // namespace rover
