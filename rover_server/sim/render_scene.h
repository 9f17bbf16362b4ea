#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <shared_mutex>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/camera/camera_model.h"
#include "common/geometry/pose2.h"

namespace rover {

class SimWorld;

// The unit rays of a camera's pixels in its own frame (x right, y down, z forward), computed once
// through the lens model so images are rendered directly in distorted coordinates. With
// `supersample` n each pixel gets n x n rays on a regular sub-pixel grid (row-major over the
// supersampled image). Rays are grouped into square tiles whose bounding cones cull rocks per frame.
class RayGrid {
 public:
  static constexpr int kTilePx = 16;

  static RayGrid FromCamera(const CameraModel& camera, int supersample = 1);

  int width() const { return width_; }  // rays per row: camera width x supersample
  int height() const { return height_; }
  int supersample() const { return supersample_; }
  const float* ray(int index) const { return &rays_[3 * static_cast<std::size_t>(index)]; }
  // Angle between neighbouring rays at this ray: the footprint a ray must average over.
  float spacing_rad(int index) const { return spacing_rad_[index]; }
  float max_spacing_rad() const { return max_spacing_rad_; }
  // The same rays and spacings as separate arrays, for four-at-a-time loads.
  const float* rays_x() const { return rays_x_.data(); }
  const float* rays_y() const { return rays_y_.data(); }
  const float* rays_z() const { return rays_z_.data(); }
  const float* spacing_data() const { return spacing_rad_.data(); }

  struct TileCone {
    float axis[3];
    float half_angle_rad;
    float cos_half, sin_half;
  };
  int tiles_x() const { return tiles_x_; }
  int tiles_y() const { return tiles_y_; }
  const TileCone& tile(int tx, int ty) const { return tiles_[ty * tiles_x_ + tx]; }

 private:
  int width_ = 0, height_ = 0, supersample_ = 1, tiles_x_ = 0, tiles_y_ = 0;
  std::vector<float> rays_;
  std::vector<float> rays_x_, rays_y_, rays_z_;
  std::vector<float> spacing_rad_;
  float max_spacing_rad_ = 0.0f;
  std::vector<TileCone> tiles_;
};

// Things only some views contain: the sky camera sees the rover from above, the goal markers and
// the calibration mat on the floor. The navigation cameras see none of them.
struct SceneOverlay {
  bool show_rover = false;
  Eigen::Isometry3d T_world_rover = Eigen::Isometry3d::Identity();
  // Goal markers painted on the ground: a white ring with a white centre dot.
  std::vector<Eigen::Vector2d> goals_xy_m;
  // A black mat of white dots lying on (draped over) the floor, centred at the mat pose.
  bool show_dot_mat = false;
  Pose2 T_world_mat;
  int mat_rows = 9;
  int mat_cols = 9;
  double mat_spacing_m = 0.10;
  double mat_dot_diameter_m = 0.02;
  double mat_border_m = 0.05;
};

// Goal marker geometry (painted rings), shared with whoever locates them in images.
inline constexpr double kGoalMarkerOuterRadiusM = 0.10;
inline constexpr double kGoalMarkerInnerRadiusM = 0.075;
inline constexpr double kGoalMarkerDotRadiusM = 0.02;

// Ids written per ray: rock ids are > 0.
inline constexpr std::int32_t kSkyId = -1;
inline constexpr std::int32_t kSoilId = 0;
inline constexpr std::int32_t kRoverId = -2;

struct Lighting {
  float ambient = 0.3f;       // diffuse light relative to the direct sun on a level surface
  float sky_radiance = 0.4f;  // sky brightness relative to a white level surface in full sun
};

// Where Trace writes, one entry per ray of the grid. Any pointer may be null.
struct TraceOutput {
  float* radiance = nullptr;      // linear scene radiance (white level surface in full sun = 1 + ambient)
  float* range_m = nullptr;       // distance from the optical centre along the ray; NaN where sky
  float* points_cam_m = nullptr;  // x y z per ray in the camera frame; NaN where sky
  std::int32_t* id = nullptr;     // rock id, kSoilId, kSkyId or kRoverId
};

// The world prepared for ray casting, built once from a SimWorld: a fine height grid of the
// terrain, soil and rock textures (prefiltered by footprint so they do not alias with distance),
// the rocks as ellipsoids with per-frame culling, and a world-static shadow mask of the rocks on
// the ground (rocks and sun do not move). Rendered terrain matches SimWorld::GroundHeight to well
// under a millimetre within kExactTerrainMarginM of the yard; farther out its relief fades over
// kTerrainFadeM into the lab floor around the yard: level (z = 0), lighter than the soil
// (kLabFloorAlbedo), out to the horizon.
//
// Trace is const and thread-safe; RebuildRocks waits for the traces in progress and holds new ones
// back until it is done (the arm takes a sample while the camera stream renders).
class RenderScene {
 public:
  static constexpr double kExactTerrainMarginM = 0.3;
  static constexpr double kTerrainFadeM = 0.4;
  static constexpr double kLabFloorAlbedo = 0.5;

  explicit RenderScene(const SimWorld& world);
  ~RenderScene();
  RenderScene(const RenderScene&) = delete;
  RenderScene& operator=(const RenderScene&) = delete;

  // Picks up rock changes (a sample taken by the arm): the terrain is kept, rocks and shadows rebuilt.
  void RebuildRocks(const SimWorld& world);

  // Casts every ray of `rays` from a camera at T_world_cam and shades what it hits.
  void Trace(const RayGrid& rays, const Eigen::Isometry3d& T_world_cam, const Lighting& lighting,
             const SceneOverlay* overlay, const TraceOutput& out) const;

  // Distance along a unit ray to the first hit of the rendered ground (rocks ignored), or nullopt.
  std::optional<double> IntersectGround(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) const;
  // Terrain height as rendered (the height grid), for tests and tools.
  double RenderedGroundHeight(double x_m, double y_m) const;
  // Fraction of direct sun reaching the ground at (x, y) past the rocks, in [0, 1].
  double GroundSunFraction(double x_m, double y_m) const;
  const Eigen::Vector3d& sun_direction() const { return sun_world_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  mutable std::shared_mutex rocks_mutex_;  // RebuildRocks exclusive; Trace and GroundSunFraction shared
  Eigen::Vector3d sun_world_;
};

// Automatic gain and sensor noise: scales the radiance so its mean over the image is
// `target_mean_dn` (gain capped at max_gain), adds N(0, sigma) noise from `rng`, rounds and clamps
// to 8 bits. Returns the gain used. With target_mean_dn <= 0 the fixed `max_gain` is used.
double ExposeImage(const float* radiance, int count, double target_mean_dn, double max_gain, double noise_sigma_dn,
                   std::mt19937& rng, std::uint8_t* out);

// Averages n x n blocks of a supersampled float image (row-major) into one value per pixel.
void BoxDownsample(const float* in, int out_width, int out_height, int n, float* out);

}  // namespace rover
