#include "rover_server/sim/excavation_map.h"

#include <cmath>

namespace rover {

double ExcavationMap::LoweringM(double x, double y) const {
  const auto it = lowering_m_.find(Key(std::lround(std::floor(x / cell_m_)), std::lround(std::floor(y / cell_m_))));
  return it == lowering_m_.end() ? 0.0 : it->second;
}

double ExcavationMap::Cut(const SimWorld& world, double x, double y, double radius, double z) {
  double removed = 0.0;
  const long c0 = std::lround(std::floor((x - radius) / cell_m_));
  const long c1 = std::lround(std::floor((x + radius) / cell_m_));
  const long r0 = std::lround(std::floor((y - radius) / cell_m_));
  const long r1 = std::lround(std::floor((y + radius) / cell_m_));
  for (long iy = r0; iy <= r1; ++iy) {
    for (long ix = c0; ix <= c1; ++ix) {
      const double cx = (ix + 0.5) * cell_m_, cy = (iy + 0.5) * cell_m_;
      if (std::hypot(cx - x, cy - y) > radius) continue;
      double& lowering = lowering_m_[Key(ix, iy)];
      const double surface = world.GroundHeight(cx, cy) - lowering;
      if (z >= surface) continue;
      removed += (surface - z) * cell_m_ * cell_m_;
      lowering += surface - z;
    }
  }
  removed_m3_ += removed;
  return removed;
}

}  // namespace rover
