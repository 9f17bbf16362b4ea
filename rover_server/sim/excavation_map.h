#pragma once

#include <cstdint>
#include <unordered_map>

#include "rover_server/sim/world.h"

namespace rover {

// Soil the scoop has cut away: how far the surface is lowered, on a sparse grid.
class ExcavationMap {
 public:
  explicit ExcavationMap(double cell_m) : cell_m_(cell_m) {}
  double LoweringM(double x_m, double y_m) const;
  // Lowers the soil to `z_m` (world) over a disc; returns the volume removed.
  double Cut(const SimWorld& world, double x_m, double y_m, double radius_m, double z_m);
  double removed_m3() const { return removed_m3_; }

 private:
  static std::uint64_t Key(long ix, long iy) {
    return (static_cast<std::uint64_t>(ix) << 32) ^ (static_cast<std::uint64_t>(iy) & 0xffffffffull);
  }
  double cell_m_;
  std::unordered_map<std::uint64_t, double> lowering_m_;
  double removed_m3_ = 0.0;
};

}  // namespace rover
