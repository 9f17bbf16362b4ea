#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "rover_server/sim/render_ground_shading.h"
#include "rover_server/sim/render_math.h"
#include "rover_server/sim/render_rover.h"
#include "rover_server/sim/render_scene_internal.h"

// One Trace call: the per-frame culling of rocks against the ray grid's tiles, and the per-pixel
// ray casting and shading (four pixels at a time where they are open ground or sky).

namespace rover {

using render::Clamp01;
using render::Dot;
using render::GroundHint;
using render::GroundSample;
using render::HeightGrid;
using render::IntersectBox;
using render::M3;
using render::RockRender;
using render::RoverPart;
using render::RoverPartAlbedo;
using render::RoverParts;
using render::ToM3;
using render::ToV3;
using render::V3;
#if ROVER_RENDER_SSE
using render::Abs4;
using render::All;
using render::Any;
using render::Clamp01x4;
using render::F4;
using render::I4;
using render::Load4;
using render::Max4;
using render::Select;
using render::Splat;
using render::Sqrt4;
#endif

namespace {

// Per frame: each rock's ray transform (camera ray -> its unit-sphere frame) and the tiles its
// bounding cone can cover, as compressed per-tile lists.
struct FrameRock {
  V3 dir_cam;       // towards the centre, camera frame
  float cos_reach;  // of the bounding sphere's angular radius plus the anti-aliasing margin
  M3 a;
  V3 o_unit;
  float bound_m;
  int index;
};

// What a ray meets among a tile's rocks: the nearest hit before the ground, and the nearest
// silhouette it passes within half a pixel of (analytic anti-aliasing).
struct RockHits {
  int hit_rock = -1;
  float hit_cover = 1.0f;  // the pixel's share of the hit rock's silhouette
  int edge_rock = -1;
  float edge_cover = 0.0f;
  float edge_t = std::numeric_limits<float>::infinity();
  V3 edge_unit{};  // the silhouette point nearest the ray, on the rock's unit sphere
};

}  // namespace

// One frame's tracing: the per-frame culling, and the per-pixel work in two forms. The common
// pixel (open ground or sky, no rock near its ray, no overlay) takes a short inlined path; every
// other pixel takes the general one. Splitting them keeps the common loop small enough for the
// compiler to hold it in registers.
class RenderScene::Impl::Frame {
 public:
  Frame(const Impl& scene, const RayGrid& grid, const Eigen::Isometry3d& T_world_cam, const Lighting& lighting,
        const SceneOverlay* overlay);

  void Run(const TraceOutput& out) const;

 private:
  // Shading of the far plain's level ground where the horizon blends into the sky.
  float SkyRadiance(V3 d) const { return lighting_.sky_radiance * (1.15f - 0.35f * std::max(0.0f, d.z)); }
  float FarGroundRadiance() const {
    return s_.terrain.outside_albedo * s_.soil_detail.mean() * (lighting_.ambient + std::max(0.0f, s_.sun.z));
  }
  // The share of the pixel above the horizon, from the ray's elevation and the pixel's size.
  static float SkyShare(V3 d, float spacing) { return Clamp01(0.5f + d.z / spacing); }

  inline void ScalarPixel(int x, int y, int tile_row, GroundHint* hint, bool* have_hint, const TraceOutput& out) const;
#if ROVER_RENDER_SSE
  // Four pixels of a row at once, if all four are open ground or sky; false (nothing written)
  // when any needs the scalar path.
  bool VectorGroup(int x, int y, int tile_row, GroundHint* hint, bool* have_hint, const TraceOutput& out) const;
  // HeightGrid::IntersectFast's fast path for the `ground` lanes of a group: the hit distance t and
  // the ground there.
  inline __attribute__((always_inline)) void IntersectGround4(I4 ground, F4 dx, F4 dy, F4 dz, const GroundHint* hint,
                                                              F4* t, F4* h, F4* gx, F4* gy, F4* albedo) const;
  // The group's outputs: sky where `sky`, else the ground at distance t along the rays.
  inline __attribute__((always_inline)) void WriteGroup(int i0, F4 rx, F4 ry, F4 rz, I4 sky, F4 radiance, F4 t,
                                                        const TraceOutput& out) const;
#endif
  __attribute__((noinline)) void GeneralPixel(int i, int tile, V3 ray_cam, V3 d, GroundHint* hint, bool* have_hint,
                                              float* radiance, float* t_out, std::int32_t* id_out) const;
  // The tile's rocks along the ray (camera frame ray_cam, world d) nearer than *best_t, which a
  // hit shortens.
  inline __attribute__((always_inline)) void IntersectRocks(int tile, V3 ray_cam, float spacing, float* best_t,
                                                            RockHits* hits) const;
  // The rover part the world ray d meets nearer than *best_t (shortened on a hit) and its entry
  // face's normal (rover frame), or -1.
  inline __attribute__((always_inline)) int IntersectRover(V3 d, float* best_t, V3* normal) const;
  // What lies behind a rock's outline: the ground hit at ground_t (infinite: none), or the sky
  // (brighter towards the horizon); the horizon itself is blended by the pixel's angular overlap
  // with it.
  inline float Background(V3 d, float ground_t, const GroundSample& ground, float spacing) const;

  const Impl& s_;
  const RayGrid& grid_;
  const Lighting& lighting_;
  const SceneOverlay* overlay_;
  M3 r_wc_;
  V3 o_;
  std::vector<FrameRock> frame_rocks_;
  std::vector<int> tile_begin_;
  std::vector<int> tile_items_;
  bool show_rover_ = false;
  std::array<RoverPart, 7> rover_parts_;
  M3 r_rover_world_{};
  V3 rover_origin_{};
};

RenderScene::Impl::Frame::Frame(const Impl& scene, const RayGrid& grid, const Eigen::Isometry3d& T_world_cam,
                                const Lighting& lighting, const SceneOverlay* overlay)
    : s_(scene), grid_(grid), lighting_(lighting), overlay_(overlay), rover_parts_(RoverParts()) {
  r_wc_ = ToM3(T_world_cam.linear());
  o_ = ToV3(T_world_cam.translation());
  const int tiles = grid.tiles_x() * grid.tiles_y();
  // Rays passing within half a pixel of a silhouette are blended with it: widen every cone by that.
  const float margin = grid.max_spacing_rad();
  std::vector<int> tile_count(tiles + 1, 0);
  std::vector<std::uint8_t> covers;
  frame_rocks_.reserve(s_.rocks.size());
  for (std::size_t k = 0; k < s_.rocks.size(); ++k) {
    const RockRender& rock = s_.rocks[k];
    const V3 v = rock.center - o_;
    const float dist = std::sqrt(Dot(v, v));
    const bool inside = dist <= rock.bound_radius;
    const V3 dir_cam = r_wc_.TransposeTimes(v * (1.0f / std::max(dist, 1e-6f)));
    const float alpha = inside ? 4.0f : std::asin(rock.bound_radius / dist) + margin;
    // Tile and rock cones overlap when the angle between their axes is below the sum of their
    // half angles: cos(angle) >= cos(h + a) = cos h cos a - sin h sin a.
    const float cos_alpha = std::cos(std::min(alpha, 3.14159f)), sin_alpha = std::sin(std::min(alpha, 3.14159f));
    const std::size_t base = covers.size();
    covers.resize(base + tiles, 0);
    bool any = false;
    for (int t = 0; t < tiles; ++t) {
      const RayGrid::TileCone& cone = grid.tile(t % grid.tiles_x(), t / grid.tiles_x());
      const bool past_half_turn = cone.half_angle_rad + alpha >= 3.14159f;
      const float cos_reach = cone.cos_half * cos_alpha - cone.sin_half * sin_alpha;
      const bool hit = past_half_turn || Dot(V3{cone.axis[0], cone.axis[1], cone.axis[2]}, dir_cam) >= cos_reach;
      covers[base + t] = hit;
      any |= hit;
    }
    if (!any) {
      covers.resize(base);
      continue;
    }
    FrameRock fr;
    // a = S^-1 Rz(-yaw) R_wc: camera-frame ray -> rock unit-sphere direction.
    for (int c = 0; c < 3; ++c) {
      const V3 col = rock.DirToUnit({r_wc_.m[c], r_wc_.m[3 + c], r_wc_.m[6 + c]});
      fr.a.m[c] = col.x;
      fr.a.m[3 + c] = col.y;
      fr.a.m[6 + c] = col.z;
    }
    fr.o_unit = rock.ToUnit(o_);
    fr.dir_cam = dir_cam;
    fr.cos_reach = alpha >= 3.14159f ? -2.0f : cos_alpha;
    fr.bound_m = rock.bound_radius;
    fr.index = static_cast<int>(k);
    frame_rocks_.push_back(fr);
    for (int t = 0; t < tiles; ++t) tile_count[t] += covers[base + t];
  }
  tile_begin_.assign(tiles + 1, 0);
  for (int t = 0; t < tiles; ++t) tile_begin_[t + 1] = tile_begin_[t] + tile_count[t];
  tile_items_.resize(tile_begin_[tiles]);
  std::vector<int> fill(tile_begin_.begin(), tile_begin_.end() - 1);
  for (std::size_t f = 0; f < frame_rocks_.size(); ++f) {
    const std::uint8_t* c = &covers[f * tiles];
    for (int t = 0; t < tiles; ++t) {
      if (c[t]) tile_items_[fill[t]++] = static_cast<int>(f);
    }
  }
  show_rover_ = overlay && overlay->show_rover;
  if (show_rover_) {
    r_rover_world_ = ToM3(overlay->T_world_rover.linear().transpose());
    rover_origin_ = ToV3(overlay->T_world_rover.translation());
  }
}

void RenderScene::Impl::Frame::Run(const TraceOutput& out) const {
  const int width = grid_.width();
  for (int y = 0; y < grid_.height(); ++y) {
    const int tile_row = (y / RayGrid::kTilePx) * grid_.tiles_x();
    GroundHint hint{};
    bool have_hint = false;
    int x = 0;
#if ROVER_RENDER_SSE
    // Four pixels at a time where all four are open ground or sky; the scalar path otherwise.
    if (!overlay_) {
      for (; x + 3 < width; x += 4) {
        if (VectorGroup(x, y, tile_row, &hint, &have_hint, out)) continue;
        for (int k = 0; k < 4; ++k) ScalarPixel(x + k, y, tile_row, &hint, &have_hint, out);
      }
    }
#endif
    for (; x < width; ++x) ScalarPixel(x, y, tile_row, &hint, &have_hint, out);
  }
}

inline void RenderScene::Impl::Frame::ScalarPixel(int x, int y, int tile_row, GroundHint* hint, bool* have_hint,
                                                  const TraceOutput& out) const {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int i = y * grid_.width() + x;
  const float* rc = grid_.ray(i);
  const V3 ray_cam{rc[0], rc[1], rc[2]};
  const V3 d = r_wc_ * ray_cam;
  const int tile = tile_row + x / RayGrid::kTilePx;
  float radiance, t = std::numeric_limits<float>::infinity();
  std::int32_t id = kSkyId;
  bool done = false;
  if (!overlay_) {
    bool rock_near = false;
    for (int it = tile_begin_[tile]; it < tile_begin_[tile + 1] && !rock_near; ++it) {
      const FrameRock& fr = frame_rocks_[tile_items_[it]];
      rock_near = Dot(fr.dir_cam, ray_cam) >= fr.cos_reach;
    }
    if (!rock_near) {
      const float spacing = grid_.spacing_rad(i);
      GroundSample g;
      const int hit = s_.terrain.IntersectFast(o_, d, *have_hint ? hint : nullptr, &t, &g);
      if (hit == HeightGrid::kMiss) {
        // Above the hills: sky, blended with the far plain within half a pixel of the horizon.
        const float sky = SkyRadiance(d);
        radiance = sky + (FarGroundRadiance() - sky) * (1.0f - SkyShare(d, spacing));
        t = std::numeric_limits<float>::infinity();
        done = true;
      } else if (hit == HeightGrid::kHit) {
        const V3 p = o_ + d * t;
        *hint = {p, g.gx, g.gy};
        *have_hint = true;
        radiance = s_.ShadeGroundInline(p, g, t * spacing, d, lighting_);
        const float sky_share = SkyShare(d, spacing);
        if (sky_share > 0.0f) radiance += (SkyRadiance(d) - radiance) * sky_share;
        id = kSoilId;
        done = true;
      }
    }
  }
  if (!done) GeneralPixel(i, tile, ray_cam, d, hint, have_hint, &radiance, &t, &id);
  if (out.radiance) out.radiance[i] = radiance;
  if (out.id) out.id[i] = id;
  const bool sky = id == kSkyId;
  if (out.range_m) out.range_m[i] = sky ? nan : t;
  if (out.points_cam_m) {
    float* pt = out.points_cam_m + 3 * static_cast<std::size_t>(i);
    if (sky) {
      pt[0] = pt[1] = pt[2] = nan;
    } else {
      pt[0] = ray_cam.x * t;
      pt[1] = ray_cam.y * t;
      pt[2] = ray_cam.z * t;
    }
  }
}

#if ROVER_RENDER_SSE
inline void RenderScene::Impl::Frame::IntersectGround4(I4 ground, F4 dx, F4 dy, F4 dz_g, const GroundHint* hint,
                                                       F4* t_out, F4* h, F4* gx, F4* gy, F4* albedo) const {
  // One root per ray, bracketed by the planes z_max and z_min, Newton from the last hit's
  // tangent plane. Lanes not in `ground` carry dz = -1 and are masked by the caller.
  constexpr float kFastTolM = 1e-4f;
  const HeightGrid& terrain = s_.terrain;
  const F4 inv_descent = -1.0f / dz_g;
  F4 lo = (o_.z - terrain.z_max) * inv_descent, hi = (o_.z - terrain.z_min) * inv_descent;
  F4 t = lo;
  if (hint) {
    const F4 slope = dz_g - hint->gx * dx - hint->gy * dy;
    const F4 guess = (hint->p.z - o_.z + hint->gx * (o_.x - hint->p.x) + hint->gy * (o_.y - hint->p.y)) / slope;
    t = Select((guess > lo) & (guess < hi), guess, lo);
  }
  I4 converged = ~ground;
  for (int k = 0; k < 30; ++k) {
    terrain.Sample4(o_.x + t * dx, o_.y + t * dy, h, gx, gy, albedo);
    const F4 f = o_.z + t * dz_g - *h;
    converged |= (Abs4(f) <= kFastTolM) | (hi - lo <= 1e-6f * hi);
    if (All(converged)) break;
    lo = Select(f > 0.0f, t, lo);
    hi = Select(f > 0.0f, hi, t);
    F4 tn = t - f / (dz_g - (*gx * dx + *gy * dy));
    tn = Select((tn > lo) & (tn < hi), tn, 0.5f * (lo + hi));
    t = Select(converged, t, tn);
  }
  *t_out = t;
}

inline void RenderScene::Impl::Frame::WriteGroup(int i0, F4 rx, F4 ry, F4 rz, I4 sky, F4 radiance, F4 t,
                                                 const TraceOutput& out) const {
  const F4 nan = Splat(std::numeric_limits<float>::quiet_NaN());
  if (out.radiance) std::memcpy(out.radiance + i0, &radiance, sizeof(radiance));
  if (out.id) {
    const I4 id = sky & kSkyId;  // kSkyId (-1) where sky, kSoilId (0) elsewhere
    std::memcpy(out.id + i0, &id, sizeof(id));
  }
  const F4 range = Select(sky, nan, t);
  if (out.range_m) std::memcpy(out.range_m + i0, &range, sizeof(range));
  if (out.points_cam_m) {
    const F4 x_m = rx * range, y_m = ry * range, z_m = rz * range;  // NaN where sky
    float* pt = out.points_cam_m + 3 * static_cast<std::size_t>(i0);
    for (int k = 0; k < 4; ++k) {
      pt[3 * k] = x_m[k];
      pt[3 * k + 1] = y_m[k];
      pt[3 * k + 2] = z_m[k];
    }
  }
}

bool RenderScene::Impl::Frame::VectorGroup(int x, int y, int tile_row, GroundHint* hint, bool* have_hint,
                                           const TraceOutput& out) const {
  const int i0 = y * grid_.width() + x;
  const HeightGrid& terrain = s_.terrain;
  if (!(o_.z > terrain.z_max)) return false;
  const F4 rx = Load4(grid_.rays_x() + i0), ry = Load4(grid_.rays_y() + i0), rz = Load4(grid_.rays_z() + i0);
  // A rock's cone reaching any of the four rays: the scalar path handles the group.
  const int tile = tile_row + x / RayGrid::kTilePx;
  for (int it = tile_begin_[tile]; it < tile_begin_[tile + 1]; ++it) {
    const FrameRock& fr = frame_rocks_[tile_items_[it]];
    if (Any(fr.dir_cam.x * rx + fr.dir_cam.y * ry + fr.dir_cam.z * rz >= fr.cos_reach)) return false;
  }
  const M3& r = r_wc_;
  const F4 dx = r.m[0] * rx + r.m[1] * ry + r.m[2] * rz;
  const F4 dy = r.m[3] * rx + r.m[4] * ry + r.m[5] * rz;
  const F4 dz = r.m[6] * rx + r.m[7] * ry + r.m[8] * rz;
  const I4 sky = dz >= 0.0f;
  const float lip2 = terrain.lipschitz * terrain.lipschitz;
  const I4 ground = (dz < 0.0f) & (dz * dz > lip2 * (dx * dx + dy * dy));
  if (!All(sky | ground)) return false;  // a ray near the horizon: the general search

  const F4 spacing = Load4(grid_.spacing_data() + i0);
  const F4 sky_radiance = lighting_.sky_radiance * (1.15f - 0.35f * Max4(dz, Splat(0.0f)));
  const F4 sky_share = Clamp01x4(0.5f + dz / spacing);
  const F4 far_ground = Splat(FarGroundRadiance());
  F4 radiance = sky_radiance + (far_ground - sky_radiance) * (1.0f - sky_share);
  F4 t = Splat(std::numeric_limits<float>::infinity());
  if (Any(ground)) {
    const F4 dz_g = Select(ground, dz, Splat(-1.0f));
    F4 h, gx, gy, albedo;
    IntersectGround4(ground, dx, dy, dz_g, *have_hint ? hint : nullptr, &t, &h, &gx, &gy, &albedo);
    // ShadeGroundInline, four at a time.
    const F4 px = o_.x + t * dx, py = o_.y + t * dy, pz = o_.z + t * dz_g;
    const F4 inv_len = 1.0f / Sqrt4(1.0f + gx * gx + gy * gy);
    const F4 nx = -gx * inv_len, ny = -gy * inv_len, nz = inv_len;
    const F4 cos_view = Max4(Splat(0.05f), Abs4(nx * dx + ny * dy + nz * dz_g));
    const F4 texels = t * spacing * s_.inv_soil_texel_m / cos_view;
    const F4 detail = s_.soil_detail.Sample4(px * s_.inv_soil_texel_m, py * s_.inv_soil_texel_m, texels);
    const F4 sun_fraction = s_.ground_sun.Sample4(px, py);
    const F4 direct = Max4(Splat(0.0f), nx * s_.sun.x + ny * s_.sun.y + nz * s_.sun.z) * sun_fraction;
    F4 shaded = albedo * detail * (lighting_.ambient + direct);
    shaded += (sky_radiance - shaded) * sky_share;
    radiance = Select(ground, shaded, radiance);
    t = Select(ground, t, Splat(std::numeric_limits<float>::infinity()));
    // The last ground hit seeds the next group.
    for (int k = 3; k >= 0; --k) {
      if (ground[k]) {
        *hint = {{px[k], py[k], pz[k]}, gx[k], gy[k]};
        *have_hint = true;
        break;
      }
    }
  }
  WriteGroup(i0, rx, ry, rz, sky, radiance, t, out);
  return true;
}
#endif

inline void RenderScene::Impl::Frame::IntersectRocks(int tile, V3 ray_cam, float spacing, float* best_t,
                                                     RockHits* hits) const {
  for (int it = tile_begin_[tile]; it < tile_begin_[tile + 1]; ++it) {
    const FrameRock& fr = frame_rocks_[tile_items_[it]];
    // Outside the bounding sphere's cone: most candidates of a tile end here, cheaply.
    if (Dot(fr.dir_cam, ray_cam) < fr.cos_reach) continue;
    const V3 du = fr.a * ray_cam;
    const float aa = Dot(du, du);
    const float tc = -Dot(fr.o_unit, du) / aa;              // closest approach to the unit sphere's centre
    if (tc <= 0.0f || tc - fr.bound_m > *best_t) continue;  // behind the camera, or behind the hit
    const V3 pc = fr.o_unit + du * tc;
    const float h2 = Dot(pc, pc);
    if (h2 >= 1.5f) continue;
    const float h = std::sqrt(h2);
    // One pixel in the rock's unit-sphere frame, at the rock.
    const float pixel_unit = spacing * tc * std::sqrt(aa);
    const float cover = Clamp01((1.0f - h) / pixel_unit + 0.5f);
    if (cover <= 0.0f) continue;
    if (h2 < 1.0f) {
      const float t = tc - std::sqrt((1.0f - h2) / aa);
      if (t > 0.0f && t < *best_t) {
        *best_t = t;
        hits->hit_rock = fr.index;
        hits->hit_cover = cover;
      }
    } else if (tc < hits->edge_t) {
      hits->edge_rock = fr.index;
      hits->edge_cover = cover;
      hits->edge_t = tc;
      hits->edge_unit = pc * (1.0f / h);
    }
  }
}

inline int RenderScene::Impl::Frame::IntersectRover(V3 d, float* best_t, V3* normal) const {
  int rover_part = -1;
  const V3 o_r = r_rover_world_ * (o_ - rover_origin_), d_r = r_rover_world_ * d;
  for (int p = 0; p < static_cast<int>(rover_parts_.size()); ++p) {
    float t;
    V3 nrm;
    if (IntersectBox(rover_parts_[p], o_r, d_r, &t, &nrm) && t < *best_t) {
      *best_t = t;
      rover_part = p;
      *normal = nrm;
    }
  }
  return rover_part;
}

inline float RenderScene::Impl::Frame::Background(V3 d, float ground_t, const GroundSample& ground,
                                                  float spacing) const {
  if (!std::isfinite(ground_t)) {
    const float sky = SkyRadiance(d);
    return sky + (FarGroundRadiance() - sky) * (1.0f - SkyShare(d, spacing));
  }
  const V3 p = o_ + d * ground_t;
  const float shaded = s_.ShadeGround(p, ground, ground_t * spacing, d, lighting_, overlay_);
  const float sky_share = SkyShare(d, spacing);
  return sky_share > 0.0f ? shaded + (SkyRadiance(d) - shaded) * sky_share : shaded;
}

void RenderScene::Impl::Frame::GeneralPixel(int i, int tile, V3 ray_cam, V3 d, GroundHint* hint, bool* have_hint,
                                            float* radiance_out, float* t_out, std::int32_t* id_out) const {
  float best_t = std::numeric_limits<float>::infinity();
  GroundSample ground_at_hit;
  const bool ground = s_.terrain.Intersect(o_, d, *have_hint ? hint : nullptr, &best_t, &ground_at_hit);
  if (ground) {
    *hint = {o_ + d * best_t, ground_at_hit.gx, ground_at_hit.gy};
    *have_hint = true;
  } else {
    best_t = std::numeric_limits<float>::infinity();
  }
  const float ground_t = best_t;
  // Rocks, with the pixel's coverage of their silhouettes: a ray passing within half a pixel of
  // an outline blends the two sides by how far it passes (analytic anti-aliasing; the truth
  // maps keep the pixel centre's answer).
  const float spacing = grid_.spacing_rad(i);
  RockHits rocks;
  IntersectRocks(tile, ray_cam, spacing, &best_t, &rocks);
  int rover_part = -1;
  V3 rover_normal{};
  if (show_rover_) rover_part = IntersectRover(d, &best_t, &rover_normal);

  float radiance;
  std::int32_t id;
  if (!std::isfinite(best_t)) {
    radiance = Background(d, ground_t, ground_at_hit, spacing);
    id = kSkyId;
  } else {
    const V3 p = o_ + d * best_t;
    const float footprint_m = best_t * spacing;
    if (rover_part >= 0) {
      const float albedo =
          RoverPartAlbedo(rover_parts_[rover_part], rover_normal, r_rover_world_ * (p - rover_origin_), footprint_m);
      const V3 n_world = r_rover_world_.TransposeTimes(rover_normal);
      radiance = albedo * (lighting_.ambient + std::max(0.0f, Dot(n_world, s_.sun)));
      id = kRoverId;
    } else if (rocks.hit_rock >= 0) {
      const RockRender& rock = s_.rocks[rocks.hit_rock];
      radiance = s_.ShadeRock(rock, p, footprint_m, d, lighting_);
      if (rocks.hit_cover < 1.0f) {
        const float behind = Background(d, ground_t, ground_at_hit, spacing);
        radiance = behind + (radiance - behind) * rocks.hit_cover;
      }
      id = static_cast<std::int32_t>(rock.id);
    } else {
      radiance = Background(d, ground_t, ground_at_hit, spacing);
      id = kSoilId;
    }
  }
  if (rocks.edge_rock >= 0 && rover_part < 0 && rocks.edge_t < best_t) {
    const RockRender& rock = s_.rocks[rocks.edge_rock];
    const V3 p_edge = rock.FromUnit(rocks.edge_unit);
    radiance += (s_.ShadeRock(rock, p_edge, rocks.edge_t * spacing, d, lighting_) - radiance) * rocks.edge_cover;
  }
  *radiance_out = radiance;
  *t_out = best_t;
  *id_out = id;
}

void RenderScene::Trace(const RayGrid& grid, const Eigen::Isometry3d& T_world_cam, const Lighting& lighting,
                        const SceneOverlay* overlay, const TraceOutput& out) const {
  std::shared_lock<std::shared_mutex> lock(rocks_mutex_);
  Impl::Frame(*impl_, grid, T_world_cam, lighting, overlay).Run(out);
}

}  // namespace rover
