#pragma once

namespace rover {

// std::floor and std::ceil of a double in int range, as integers: the same values, without the
// libm call that x86-64's baseline (no SSE4.1 roundsd) makes. For the per-candidate and
// per-sample loops of the terrain map, where that call was a measurable share of the time.
inline int FloorToInt(double x) {
  const int i = static_cast<int>(x);
  return i - (static_cast<double>(i) > x);
}
inline int CeilToInt(double x) {
  const int i = static_cast<int>(x);
  return i + (static_cast<double>(i) < x);
}

}  // namespace rover
