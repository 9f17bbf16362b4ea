#pragma once

#include <array>
#include <vector>

#include "proto/perception.pb.h"
#include "rover_server/perception/terrain_map.h"

namespace rover {

// A triangle mesh over a terrain map's points (thesis figs. 3.9-3.10): Delaunay triangulation in
// the left image plane, which keeps the mesh a single-valued surface as the camera sees it, with
// triangles that span depth discontinuities cut away.
struct TerrainMesh {
  std::vector<int> vertices;                 // indices into TerrainMap::points
  std::vector<std::array<int, 3>> triangles; // indices into `vertices`
};

struct TerrainMeshOptions {
  double max_edge_m = 0.15;   // cut triangles with a 3-D edge longer than this (metric maps)
  double max_edge_px = 24.0;  // ... or an image edge longer than this (always)
};

// The mesh options a map's options ask for (TerrainMapOptions.mesh_max_edge_m, 0 = the default).
TerrainMeshOptions MeshOptionsFor(const proto::TerrainMapOptions& options);

// Points without 3-D coordinates are meshed in the image plane only (the max_edge_m test is
// skipped for them). Duplicate pixels keep the first point.
TerrainMesh BuildTerrainMesh(const TerrainMap& map, const TerrainMeshOptions& options = {});

}  // namespace rover
