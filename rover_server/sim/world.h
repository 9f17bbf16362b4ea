#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/world.pb.h"

namespace rover {

// A rock as the simulator sees it: an ellipsoid, yawed, partly sunk into the ground.
struct RockModel {
  std::uint32_t id = 0;
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();  // world frame
  Eigen::Vector3d radii_m = Eigen::Vector3d::Ones();   // semi-axes in the rock's frame
  double yaw_rad = 0.0;
  bool sample = false;
  double albedo = 0.3;
  double texture_scale_m = 0.01;
  std::uint64_t texture_seed = 0;

  // Radius of the smallest vertical cylinder around the rock.
  double footprint_radius_m() const { return std::max(radii_m.x(), radii_m.y()); }
  double top_z_m() const { return center_m.z() + radii_m.z(); }
  // Top surface height at (x, y), or -infinity outside the rock's footprint.
  double TopAt(double x_m, double y_m) const;
  // True when the world point lies inside the ellipsoid.
  bool Contains(const Eigen::Vector3d& p_world) const;
  // Outward unit normal of the ellipsoid at (or near) a surface point.
  Eigen::Vector3d NormalAt(const Eigen::Vector3d& p_world) const;
};

// The simulated yard: terrain height, soil softness, rocks and pits, and the sun. Built once from
// a World message (random fill expanded deterministically from its seed); the only change after
// that is a sample rock being picked up.
class SimWorld {
 public:
  static StatusOr<SimWorld> FromProto(const proto::World& world);
  static StatusOr<SimWorld> LoadFile(const std::string& path);

  // The world as built: listed content plus the random fill, with ids and defaults assigned.
  const proto::World& spec() const { return spec_; }
  double size_x_m() const { return spec_.size_x_m(); }
  double size_y_m() const { return spec_.size_y_m(); }
  bool InsideYard(double x_m, double y_m) const {
    return x_m >= 0.0 && y_m >= 0.0 && x_m <= size_x_m() && y_m <= size_y_m();
  }
  Pose2 start_pose() const;

  // Terrain (relief and pits, no rocks) height and unit normal.
  double GroundHeight(double x_m, double y_m) const;
  Eigen::Vector3d GroundNormal(double x_m, double y_m) const;
  // Soil softness in [0, 1] at (x, y).
  double Softness(double x_m, double y_m) const;
  // The highest surface at (x, y), ground or rock; `rock_id` gets the rock's id, or 0 for ground.
  double SurfaceHeight(double x_m, double y_m, std::uint32_t* rock_id = nullptr) const;

  const std::vector<RockModel>& rocks() const { return rocks_; }
  const RockModel* FindRock(std::uint32_t id) const;
  // Rocks whose footprint comes within `radius_m` of (x, y).
  std::vector<const RockModel*> RocksNear(double x_m, double y_m, double radius_m) const;
  // Removes a rock (a sample the arm picked up). Returns false if there is no such rock.
  bool RemoveRock(std::uint32_t id);

  // Unit vector pointing towards the sun.
  Eigen::Vector3d SunDirection() const;
  double soil_albedo() const { return spec_.soil_albedo(); }

 private:
  struct Wave {
    double kx, ky, phase, amplitude;
  };
  void BuildGrid();

  proto::World spec_;
  std::vector<Wave> waves_;
  std::vector<RockModel> rocks_;
  // Uniform grid over the yard: rock indices whose footprint touches each cell.
  double grid_cell_m_ = 0.25;
  int grid_cols_ = 0, grid_rows_ = 0;
  std::vector<std::vector<int>> grid_;
};

}  // namespace rover
