#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rover_server/perception/texture_signature.h"

namespace rover {

// One matched, triangulated point of a terrain map. 40 bytes.
struct TerrainPoint {
  float u = 0.f, v = 0.f;              // left image pixel
  float u_right = 0.f, v_right = 0.f;  // subpixel match in the right image
  float score = 0.f;                   // correlation score of the match
  float range_sigma_m = 0.f;           // 1-sigma range uncertainty; 0 without metric geometry
  Eigen::Vector3f p_left_m = Eigen::Vector3f::Zero();  // left camera frame (x right, y down, z fwd)
  std::uint8_t step_px = 0;            // the level that found it: 16, 8, 4, 2 or 1
  bool has_xyz = false;                // false when the geometry has no metric scale
  float disparity() const { return u - u_right; }
};

// What one level of the refinement did, for logs, --json and the thesis's figures 3.4-3.8.
struct TerrainLevelStats {
  int step_px = 0;
  int examined = 0;     // grid points looked at
  int interesting = 0;  // whose texture departs from the ground's
  int matched = 0;      // correlated above threshold (and passing the enabled checks)
  int dangerous = 0;    // close enough to be refined at the next level
  int grown = 0;        // last level only: matched afterwards near their neighbours' disparity
};

struct TerrainStageTimes {
  double wavelet_ms = 0, signature_ms = 0, interest_ms = 0, correlation_ms = 0, triangulation_ms = 0;
  double total_ms = 0;
};

// A terrain map: the output of one stereo pair through thesis 3.1.
struct TerrainMap {
  int width = 0, height = 0;
  std::vector<TerrainPoint> points;
  std::vector<TerrainLevelStats> levels;
  TerrainStageTimes times;
  TextureSignature ground;  // the ground signature this frame was compared against
  // Every grid point the interest operator accepted, at any level, packed u | v << 16 (thesis
  // figs. 3.4-3.8 show them).
  std::vector<std::uint32_t> interesting_uv;
};

}  // namespace rover
