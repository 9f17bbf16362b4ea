#include "rover_server/sim/render_rocks.h"

#include "rover_server/sim/render_noise.h"
#include "rover_server/sim/render_scene_internal.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace render {

std::vector<RockRender> BuildRockRenders(const SimWorld& world, V3 sun) {
  std::vector<RockRender> rocks;
  for (const RockModel& m : world.rocks()) {
    RockRender r;
    r.id = m.id;
    r.center = ToV3(m.center_m);
    r.cos_yaw = static_cast<float>(std::cos(m.yaw_rad));
    r.sin_yaw = static_cast<float>(std::sin(m.yaw_rad));
    r.inv_radii = {static_cast<float>(1.0 / m.radii_m.x()), static_cast<float>(1.0 / m.radii_m.y()),
                   static_cast<float>(1.0 / m.radii_m.z())};
    r.min_radius = static_cast<float>(m.radii_m.minCoeff());
    r.bound_radius = static_cast<float>(m.radii_m.maxCoeff()) * 1.0001f;
    r.albedo = static_cast<float>(m.albedo);
    r.inv_texture_scale = static_cast<float>(1.0 / std::max(1e-3, m.texture_scale_m));
    const std::uint64_t h = Mix64(m.texture_seed);
    r.texture_offset = {static_cast<float>(h & 0xffff) / 65536.0f * NoiseVolume::kSize,
                        static_cast<float>((h >> 16) & 0xffff) / 65536.0f * NoiseVolume::kSize,
                        static_cast<float>((h >> 32) & 0xffff) / 65536.0f * NoiseVolume::kSize};
    rocks.push_back(r);
  }
  // Which rocks can shadow which: the sun ray from rock i's bounding sphere passes rock j's.
  for (std::size_t i = 0; i < rocks.size(); ++i) {
    for (std::size_t j = 0; j < rocks.size(); ++j) {
      if (i == j) continue;
      const V3 v = rocks[j].center - rocks[i].center;
      const float along = Dot(v, sun);
      const float reach = rocks[i].bound_radius + rocks[j].bound_radius;
      if (along < -reach) continue;
      const V3 perp = v - sun * along;
      if (Dot(perp, perp) < reach * reach) rocks[i].occluders.push_back(static_cast<int>(j));
    }
  }
  return rocks;
}

}  // namespace render

using render::Clamp01;
using render::Dot;
using render::Normalized;
using render::RockRender;
using render::RockSunFraction;
using render::Smoothstep;
using render::V3;


float RenderScene::Impl::ShadeRock(const RockRender& rock, V3 p, float footprint_m, V3 view_dir,
                                   const Lighting& lighting) const {
  V3 n = rock.NormalAt(p);
  const float cos_view = std::max(0.05f, std::abs(Dot(n, view_dir)));
  // Footprint in texture units: features of about one unit are the rock's grain.
  const float f = footprint_m / cos_view * rock.inv_texture_scale;
  const V3 local = rock.ToLocal(p) * rock.inv_texture_scale + rock.texture_offset;
  // Coarse facets with sharp boundaries (the "edgy" texture the wavelet operator fires on),
  // sharpening only as far as the footprint resolves, and fading to the mean beyond it. The same
  // field bumps the normal, so facet boundaries shade as creases rather than paint.
  const float facets_weight = Smoothstep(2.0f, 0.5f, f);
  float tex = 1.0f;
  if (facets_weight > 0.0f) {
    const float n1 = rock_noise.Sample(local);
    const float sharpness = std::min(5.0f, 1.0f + 1.5f / std::max(f, 1e-3f));
    const float ramp = (n1 - 0.5f) * sharpness + 0.5f;
    const float facet = Clamp01(ramp);
    tex *= 1.0f + 0.36f * facets_weight * (2.0f * facet - 1.0f);
    constexpr float kStep = 0.08f;
    const float gx = (rock_noise.Sample({local.x + kStep, local.y, local.z}) - n1) * (1.0f / kStep);
    const float gy = (rock_noise.Sample({local.x, local.y + kStep, local.z}) - n1) * (1.0f / kStep);
    const float gz = (rock_noise.Sample({local.x, local.y, local.z + kStep}) - n1) * (1.0f / kStep);
    // Slope of the bump height per metre: relief of about a third of the grain size.
    const float k = 0.3f * facets_weight * (0.4f + 0.6f * (ramp > 0.0f && ramp < 1.0f ? sharpness : 0.0f));
    const V3 g{k * (rock.cos_yaw * gx - rock.sin_yaw * gy), k * (rock.sin_yaw * gx + rock.cos_yaw * gy), k * gz};
    n = Normalized(n - (g - n * Dot(g, n)));
    const float fine_weight = Smoothstep(0.8f, 0.2f, f);
    if (fine_weight > 0.0f) {
      const float n2 = rock_noise.Sample({local.y * 2.7f + 11.3f, local.z * 2.7f + 5.1f, local.x * 2.7f + 3.7f});
      // Cracks: thin dark lines along a level set of the finer noise.
      const float crack = 1.0f - Smoothstep(0.0f, 0.03f, std::abs(n2 - 0.5f));
      tex *= 1.0f - 0.3f * fine_weight * crack;
      // Speckle: mineral grains a fifth of the grain size, light and dark.
      const float speckle_weight = Smoothstep(0.25f, 0.08f, f);
      if (speckle_weight > 0.0f) {
        const float n3 = rock_noise.Sample({local.z * 5.3f + 2.9f, local.y * 5.3f + 7.7f, local.x * 5.3f + 13.1f});
        tex *= 1.0f + 0.2f * speckle_weight * (Clamp01((n3 - 0.5f) * 4.0f + 0.5f) - 0.5f);
      }
    }
  }
  const float tone = rock_noise.Sample({local.z * 0.35f + 17.0f, local.x * 0.35f + 9.0f, local.y * 0.35f + 1.0f});
  tex *= 0.85f + 0.3f * tone;
  float sun_fraction = 1.0f;
  const float ndl = Dot(n, sun);
  if (ndl > 0.0f) {
    for (int j : rock.occluders) {
      sun_fraction *= RockSunFraction(rocks[j], p, sun, 0.5f * footprint_m);
      if (sun_fraction <= 0.0f) break;
    }
  }
  return rock.albedo * tex * (lighting.ambient + std::max(0.0f, ndl) * sun_fraction);
}

}  // namespace rover
