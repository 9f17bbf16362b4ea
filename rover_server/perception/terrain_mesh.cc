#include "rover_server/perception/terrain_mesh.h"

#include <cmath>
#include <unordered_map>

#include <opencv2/imgproc.hpp>

namespace rover {

TerrainMeshOptions MeshOptionsFor(const proto::TerrainMapOptions& options) {
  TerrainMeshOptions mesh;
  if (options.mesh_max_edge_m() > 0.0) mesh.max_edge_m = options.mesh_max_edge_m();
  return mesh;
}

TerrainMesh BuildTerrainMesh(const TerrainMap& map, const TerrainMeshOptions& options) {
  TerrainMesh mesh;
  if (map.points.size() < 3 || map.width <= 0 || map.height <= 0) return mesh;
  // Subdiv2D needs a bounding rectangle a little larger than the points.
  cv::Subdiv2D subdiv(cv::Rect(-2, -2, map.width + 4, map.height + 4));
  std::unordered_map<int, int> vertex_of_subdiv;  // Subdiv2D vertex id -> mesh vertex
  std::unordered_map<long long, int> seen_pixel;
  for (int i = 0; i < static_cast<int>(map.points.size()); ++i) {
    const TerrainPoint& p = map.points[i];
    const long long key = static_cast<long long>(std::lround(p.v)) * (map.width + 8) + std::lround(p.u);
    if (!seen_pixel.emplace(key, i).second) continue;
    const int id = subdiv.insert(cv::Point2f(p.u, p.v));
    vertex_of_subdiv[id] = static_cast<int>(mesh.vertices.size());
    mesh.vertices.push_back(i);
  }
  std::vector<cv::Vec6f> triangles;
  subdiv.getTriangleList(triangles);
  mesh.triangles.reserve(triangles.size());
  const double max_px2 = options.max_edge_px * options.max_edge_px;
  const double max_m2 = options.max_edge_m * options.max_edge_m;
  for (const cv::Vec6f& t : triangles) {
    std::array<int, 3> tri{};
    bool valid = true;
    for (int k = 0; k < 3 && valid; ++k) {
      int edge = 0, vertex = 0;
      subdiv.locate(cv::Point2f(t[2 * k], t[2 * k + 1]), edge, vertex);
      auto it = vertex_of_subdiv.find(vertex);
      if (it == vertex_of_subdiv.end()) {
        valid = false;  // a corner of Subdiv2D's outer triangle
      } else {
        tri[k] = it->second;
      }
    }
    if (!valid) continue;
    for (int k = 0; k < 3 && valid; ++k) {
      const TerrainPoint& a = map.points[mesh.vertices[tri[k]]];
      const TerrainPoint& b = map.points[mesh.vertices[tri[(k + 1) % 3]]];
      const double du = a.u - b.u, dv = a.v - b.v;
      if (du * du + dv * dv > max_px2) valid = false;
      if (valid && a.has_xyz && b.has_xyz && (a.p_left_m - b.p_left_m).squaredNorm() > max_m2) valid = false;
    }
    if (valid) mesh.triangles.push_back(tri);
  }
  return mesh;
}

}  // namespace rover
