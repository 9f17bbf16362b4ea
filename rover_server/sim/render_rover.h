#pragma once

// The rover as the sky camera sees it from above: its body and six wheels as boxes in the rover
// frame. Internal to rover_sim_cameras.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include "rover_server/sim/render_math.h"

namespace rover {
namespace render {

// A box in the rover frame, for the sky camera's view of the rover.
struct RoverPart {
  float lo[3], hi[3];
  float albedo;
  bool has_cross;
};

// The body (part 0, with the cross bars on top) and the six wheels.
std::array<RoverPart, 7> RoverParts();

// Slab test; on a hit returns the entry distance and the entry face's outward normal (box frame).
// Inline: the sky camera tests every ray against all seven boxes.
inline bool IntersectBox(const RoverPart& b, V3 o, V3 d, float* t_hit, V3* normal) {
  float lo = 0.0f, hi = std::numeric_limits<float>::infinity();
  int axis = -1;
  float sign = 0.0f;
  const float origin[3] = {o.x, o.y, o.z}, dir[3] = {d.x, d.y, d.z};
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12f) {
      if (origin[a] < b.lo[a] || origin[a] > b.hi[a]) return false;
      continue;
    }
    float ta = (b.lo[a] - origin[a]) / dir[a], tb = (b.hi[a] - origin[a]) / dir[a];
    float face = -1.0f;
    if (ta > tb) {
      std::swap(ta, tb);
      face = 1.0f;
    }
    if (ta > lo) {
      lo = ta;
      axis = a;
      sign = face;
    }
    hi = std::min(hi, tb);
    if (lo > hi) return false;
  }
  if (axis < 0) return false;  // origin inside the box
  *t_hit = lo;
  *normal = {axis == 0 ? sign : 0.0f, axis == 1 ? sign : 0.0f, axis == 2 ? sign : 0.0f};
  return true;
}

// The albedo of `part` where a ray entered it through the face with normal n (rover frame) at q
// (rover frame): the body's top carries the white cross bars, smoothed over the ray's footprint.
float RoverPartAlbedo(const RoverPart& part, V3 n, V3 q, float footprint_m);

}  // namespace render
}  // namespace rover
