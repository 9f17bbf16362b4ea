// The products made from a terrain map: the mesh, the planners' height grid, the world map.
#include <gtest/gtest.h>

#include "rover_server/perception/height_grid.h"
#include "rover_server/perception/terrain_mesh.h"
#include "rover_server/perception/world_map.h"

namespace rover {
namespace {

TerrainMap GridMap(int n, double depth_jump_at_u = 1e9) {
  TerrainMap map;
  map.width = map.height = 200;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      TerrainPoint p;
      p.u = 20.0f + 8.0f * x;
      p.v = 20.0f + 8.0f * y;
      p.has_xyz = true;
      const float z = p.u > depth_jump_at_u ? 3.0f : 1.0f;
      p.p_left_m = Eigen::Vector3f(0.01f * x, 0.01f * y, z);
      map.points.push_back(p);
    }
  return map;
}

TEST(TerrainMeshTest, ARegularGridBecomesTwoTrianglesPerCell) {
  const TerrainMap map = GridMap(5);
  const TerrainMesh mesh = BuildTerrainMesh(map);
  EXPECT_EQ(mesh.vertices.size(), 25u);
  EXPECT_EQ(mesh.triangles.size(), 2u * 4 * 4);
}

TEST(TerrainMeshTest, TrianglesAcrossADepthJumpAreCut) {
  const TerrainMap map = GridMap(5, 45.0f);  // columns at u > 45 are two metres further
  const TerrainMesh mesh = BuildTerrainMesh(map);
  for (const auto& t : mesh.triangles) {
    const float z0 = map.points[mesh.vertices[t[0]]].p_left_m.z();
    for (int k = 1; k < 3; ++k) EXPECT_EQ(map.points[mesh.vertices[t[k]]].p_left_m.z(), z0);
  }
  EXPECT_LT(mesh.triangles.size(), 2u * 4 * 4);
  EXPECT_GT(mesh.triangles.size(), 0u);
}

TEST(TerrainMeshTest, TheMapOptionsSetWhereTheMeshIsCut) {
  // A ramp whose columns step 0.18 m in depth: cut at the default 0.15 m, kept at 0.2 m.
  TerrainMap map = GridMap(4);
  for (TerrainPoint& p : map.points) p.p_left_m.z() = 1.0f + 0.18f * (p.u - 20.0f) / 8.0f;
  proto::TerrainMapOptions options;
  EXPECT_EQ(MeshOptionsFor(options).max_edge_m, TerrainMeshOptions().max_edge_m);  // 0: the default
  EXPECT_TRUE(BuildTerrainMesh(map, MeshOptionsFor(options)).triangles.empty());
  options.set_mesh_max_edge_m(0.2);
  EXPECT_EQ(BuildTerrainMesh(map, MeshOptionsFor(options)).triangles.size(), 2u * 3 * 3);
}

TEST(TerrainMeshTest, TooFewPointsGiveAnEmptyMesh) {
  EXPECT_TRUE(BuildTerrainMesh(GridMap(1)).triangles.empty());
}

TEST(HeightGridTest, KeepsTheHighestPointPerCell) {
  HeightGrid grid(0.1, 0.0, 1.0, -0.5, 0.5);
  EXPECT_EQ(grid.cols(), 10);
  EXPECT_EQ(grid.rows(), 10);
  EXPECT_TRUE(std::isnan(grid.MaxHeightAt(0.55, 0.05)));
  grid.Add({0.55f, 0.05f, 0.02f});
  grid.Add({0.56f, 0.06f, 0.07f});
  grid.Add({0.57f, 0.07f, -0.01f});
  grid.Add({5.0f, 0.0f, 1.0f});  // outside: ignored
  EXPECT_FLOAT_EQ(grid.MaxHeightAt(0.55, 0.05), 0.07f);
  EXPECT_EQ(grid.CountAt(0.55, 0.05), 3u);
  EXPECT_EQ(grid.known_cells(), 1u);
}

TEST(WorldMapTest, MapsFromTwoPosesLandInOneFrame) {
  WorldMap world(0.05, 100000);
  Eigen::Isometry3d first = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d second = Eigen::Isometry3d::Identity();
  second.translation() = Eigen::Vector3d(1.0, 0.0, 0.0);  // drove a metre forward
  world.Insert(first, {{2.0f, 0.0f, 0.1f}});
  world.Insert(second, {{1.0f, 0.0f, 0.1f}});  // the same rock, seen a metre closer
  EXPECT_EQ(world.maps_inserted(), 2u);
  ASSERT_EQ(world.size(), 1u);
  EXPECT_NEAR(world.Points()[0].x(), 2.0f, 1e-5f);
}

TEST(WorldMapTest, MemoryIsBoundedByDroppingTheFarthestVoxels) {
  WorldMap world(0.1, 50);
  std::vector<Eigen::Vector3f> far_points, near_points;
  for (int i = 0; i < 100; ++i) far_points.push_back({20.0f + 0.1f * i, 0.0f, 0.0f});
  for (int i = 0; i < 40; ++i) near_points.push_back({0.1f * i, 0.0f, 0.0f});
  world.Insert(Eigen::Isometry3d::Identity(), far_points);
  world.Insert(Eigen::Isometry3d::Identity(), near_points);
  EXPECT_EQ(world.size(), 50u);
  int near_kept = 0;
  for (const auto& p : world.Points()) near_kept += p.x() < 10.0f;
  EXPECT_EQ(near_kept, 40);
}

}  // namespace
}  // namespace rover
