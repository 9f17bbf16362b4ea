#include "rover_server/sim/world.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "common/options/options_loader.h"

namespace rover {
namespace {

Status CheckFinite(double v, const std::string& what) {
  return std::isfinite(v) ? Status::Ok() : Status::Error(what + " must be finite");
}

constexpr std::uint32_t kMaxReliefWaves = 64;
constexpr std::uint32_t kMaxSoilPatches = 1000;
constexpr int kMaxRandomRocks = 2000;  // the thesis's yards hold tens

Status ValidateWorld(const proto::World& w) {
  if (!(w.size_x_m() > 0.5 && w.size_x_m() <= 200.0) || !(w.size_y_m() > 0.5 && w.size_y_m() <= 200.0)) {
    return Status::Error("world size_x_m and size_y_m must be in (0.5, 200] m");
  }
  if (w.relief().amplitude_m() < 0.0 || w.relief().amplitude_m() > 0.5) {
    return Status::Error("relief.amplitude_m must be in [0, 0.5] m (gentle relief)");
  }
  if (w.relief().amplitude_m() > 0.0 && !(w.relief().wavelength_m() > 0.1)) {
    return Status::Error("relief.wavelength_m must be > 0.1 m when there is relief");
  }
  // Every height sample sums the waves, and the fill places its rocks one overlap test against all
  // placed before: bounded here so that no world file can make the simulator hang or run out of
  // memory while it builds.
  if (w.relief().waves() > kMaxReliefWaves) {
    return Status::Error("relief.waves must be at most " + std::to_string(kMaxReliefWaves));
  }
  if (w.random().soil_patches() > kMaxSoilPatches) {
    return Status::Error("random.soil_patches must be at most " + std::to_string(kMaxSoilPatches));
  }
  if (w.base_softness() < 0.0 || w.base_softness() > 1.0) return Status::Error("base_softness must be in [0, 1]");
  for (const auto& s : w.soils()) {
    if (s.softness() < 0.0 || s.softness() > 1.0 || !(s.radius_m() > 0.0)) {
      return Status::Error("every soil patch needs softness in [0, 1] and radius_m > 0");
    }
  }
  for (const auto& r : w.rocks()) {
    for (double v : {r.x_m(), r.y_m(), r.radius_x_m(), r.radius_y_m(), r.radius_z_m(), r.yaw_deg(), r.embed_m()}) {
      if (auto s = CheckFinite(v, "rock " + std::to_string(r.id()) + " fields"); !s.ok()) return s;
    }
    if (!(r.radius_x_m() > 0.0) || !(r.radius_y_m() > 0.0) || !(r.radius_z_m() > 0.0) ||
        r.radius_x_m() > 2.0 || r.radius_y_m() > 2.0 || r.radius_z_m() > 2.0) {
      return Status::Error("rock " + std::to_string(r.id()) + ": radii must be in (0, 2] m");
    }
    if (r.embed_m() < 0.0 || r.embed_m() >= 2.0 * r.radius_z_m()) {
      return Status::Error("rock " + std::to_string(r.id()) + ": embed_m must be in [0, 2 radius_z_m)");
    }
  }
  for (const auto& p : w.pits()) {
    if (!(p.radius_m() > 0.0) || p.depth_m() < 0.0 || p.depth_m() > 1.0) {
      return Status::Error("every pit needs radius_m > 0 and depth_m in [0, 1]");
    }
  }
  if (w.has_sun() && (w.sun().elevation_deg() <= 0.0 || w.sun().elevation_deg() > 90.0)) {
    return Status::Error("sun.elevation_deg must be in (0, 90]");
  }
  const auto& f = w.random();
  if (f.obstacle_rocks_per_m2() < 0 || f.obstacle_rocks_per_m2() > 20 || f.sample_rocks_per_m2() < 0 ||
      f.sample_rocks_per_m2() > 50) {
    return Status::Error("random fill densities must be in [0, 20] obstacles and [0, 50] samples per m^2");
  }
  const double fill_rocks = (f.obstacle_rocks_per_m2() + f.sample_rocks_per_m2()) * w.size_x_m() * w.size_y_m();
  if (fill_rocks > kMaxRandomRocks) {
    return Status::Error("the random fill would place about " + std::to_string(static_cast<long>(fill_rocks)) +
                         " rocks; at most " + std::to_string(kMaxRandomRocks) +
                         " (lower the densities or the yard's size)");
  }
  if (f.obstacle_rocks_per_m2() > 0 &&
      !(f.obstacle_radius_min_m() > 0 && f.obstacle_radius_max_m() >= f.obstacle_radius_min_m())) {
    return Status::Error("random fill needs 0 < obstacle_radius_min_m <= obstacle_radius_max_m");
  }
  if (f.sample_rocks_per_m2() > 0 &&
      !(f.sample_size_min_m() > 0 && f.sample_size_max_m() >= f.sample_size_min_m())) {
    return Status::Error("random fill needs 0 < sample_size_min_m <= sample_size_max_m");
  }
  if (w.start_x_m() < 0 || w.start_x_m() > w.size_x_m() || w.start_y_m() < 0 || w.start_y_m() > w.size_y_m()) {
    return Status::Error("the start pose must lie inside the yard");
  }
  return Status::Ok();
}

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// Derives a child seed so each part of the fill draws from its own stream: adding samples to a
// world does not move its obstacles.
std::uint64_t SubSeed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

bool Overlaps(const proto::World& w, double x, double y, double r, double margin) {
  for (const auto& rock : w.rocks()) {
    const double other = std::max(rock.radius_x_m(), rock.radius_y_m());
    if (std::hypot(rock.x_m() - x, rock.y_m() - y) < r + other + margin) return true;
  }
  return false;
}

// Places `count` rocks drawn by `make` where they fit: inside the yard, off the start, apart.
template <typename MakeRock>
void Scatter(proto::World* w, std::mt19937_64& rng, int count, double margin, MakeRock make) {
  const auto& f = w->random();
  for (int placed = 0, tries = 0; placed < count && tries < count * 50; ++tries) {
    proto::Rock rock = make(rng);
    const double r = std::max(rock.radius_x_m(), rock.radius_y_m());
    const double x = Uniform(rng, r, w->size_x_m() - r);
    const double y = Uniform(rng, r, w->size_y_m() - r);
    if (std::hypot(x - w->start_x_m(), y - w->start_y_m()) < f.keep_clear_radius_m() + r) continue;
    if (Overlaps(*w, x, y, r, margin)) continue;
    rock.set_x_m(x);
    rock.set_y_m(y);
    *w->add_rocks() = rock;
    ++placed;
  }
}

int PoissonCount(std::mt19937_64& rng, double mean) {
  if (!(mean > 0.0)) return 0;
  return std::poisson_distribution<int>(mean)(rng);
}

void ExpandRandomFill(proto::World* w) {
  const auto& f = w->random();
  const double area = w->size_x_m() * w->size_y_m();
  std::mt19937_64 soil_rng(SubSeed(f.seed(), 1));
  for (std::uint32_t i = 0; i < f.soil_patches(); ++i) {
    auto* patch = w->add_soils();
    patch->set_x_m(Uniform(soil_rng, 0, w->size_x_m()));
    patch->set_y_m(Uniform(soil_rng, 0, w->size_y_m()));
    patch->set_radius_m(Uniform(soil_rng, 0.3, 1.0));
    patch->set_softness(Uniform(soil_rng, 0.0, 1.0));
  }
  std::mt19937_64 obstacle_rng(SubSeed(f.seed(), 2));
  Scatter(w, obstacle_rng, PoissonCount(obstacle_rng, f.obstacle_rocks_per_m2() * area), 0.05,
          [&](std::mt19937_64& rng) {
            proto::Rock rock;
            const double a = Uniform(rng, f.obstacle_radius_min_m(), f.obstacle_radius_max_m());
            rock.set_radius_x_m(a);
            rock.set_radius_y_m(a * Uniform(rng, 0.6, 1.0));
            rock.set_radius_z_m(a * Uniform(rng, 0.45, 1.0));
            rock.set_embed_m(rock.radius_z_m() * Uniform(rng, 0.2, 0.6));
            rock.set_yaw_deg(Uniform(rng, 0, 180));
            return rock;
          });
  std::mt19937_64 sample_rng(SubSeed(f.seed(), 3));
  Scatter(w, sample_rng, PoissonCount(sample_rng, f.sample_rocks_per_m2() * area), 0.03,
          [&](std::mt19937_64& rng) {
            proto::Rock rock;
            const double a = 0.5 * Uniform(rng, f.sample_size_min_m(), f.sample_size_max_m());
            rock.set_radius_x_m(a);
            rock.set_radius_y_m(a * Uniform(rng, 0.7, 1.0));
            rock.set_radius_z_m(a * Uniform(rng, 0.55, 0.9));
            rock.set_embed_m(rock.radius_z_m() * Uniform(rng, 0.1, 0.35));
            rock.set_yaw_deg(Uniform(rng, 0, 180));
            rock.set_sample(true);
            return rock;
          });
}

}  // namespace

double RockModel::TopAt(double x_m, double y_m) const {
  const double dx = x_m - center_m.x(), dy = y_m - center_m.y();
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  const double u = (c * dx + s * dy) / radii_m.x();
  const double v = (-s * dx + c * dy) / radii_m.y();
  const double q = 1.0 - u * u - v * v;
  if (q < 0.0) return -std::numeric_limits<double>::infinity();
  return center_m.z() + radii_m.z() * std::sqrt(q);
}

bool RockModel::Contains(const Eigen::Vector3d& p) const {
  const double dx = p.x() - center_m.x(), dy = p.y() - center_m.y();
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  const double u = (c * dx + s * dy) / radii_m.x();
  const double v = (-s * dx + c * dy) / radii_m.y();
  const double w = (p.z() - center_m.z()) / radii_m.z();
  return u * u + v * v + w * w <= 1.0;
}

Eigen::Vector3d RockModel::NormalAt(const Eigen::Vector3d& p) const {
  const double dx = p.x() - center_m.x(), dy = p.y() - center_m.y();
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  const double u = c * dx + s * dy, v = -s * dx + c * dy, w = p.z() - center_m.z();
  // Gradient of the implicit ellipsoid in the rock frame, rotated back to the world.
  const double gu = u / (radii_m.x() * radii_m.x());
  const double gv = v / (radii_m.y() * radii_m.y());
  const double gw = w / (radii_m.z() * radii_m.z());
  Eigen::Vector3d n(c * gu - s * gv, s * gu + c * gv, gw);
  const double norm = n.norm();
  return norm > 0.0 ? Eigen::Vector3d(n / norm) : Eigen::Vector3d::UnitZ();
}

StatusOr<SimWorld> SimWorld::LoadFile(const std::string& path) {
  proto::World world;
  if (Status s = MergeTextProtoFile(path, &world); !s.ok()) return s;
  StatusOr<SimWorld> built = FromProto(world);
  if (!built.ok()) return Status::Error(path + ": " + built.status().message());
  return built;
}

StatusOr<SimWorld> SimWorld::FromProto(const proto::World& input) {
  if (Status s = ValidateWorld(input); !s.ok()) return s;
  SimWorld world;
  world.spec_ = input;
  proto::World& w = world.spec_;
  if (w.soil_albedo() <= 0.0) w.set_soil_albedo(0.35);
  if (!w.has_sun()) {
    w.mutable_sun()->set_azimuth_deg(135.0);
    w.mutable_sun()->set_elevation_deg(45.0);
  }
  ExpandRandomFill(&w);

  // Relief: a few long waves in seeded directions, amplitudes summing to the requested peak.
  const auto& relief = w.relief();
  if (relief.amplitude_m() > 0.0) {
    std::mt19937_64 rng(SubSeed(w.random().seed(), 0));
    const int n = relief.waves() > 0 ? static_cast<int>(relief.waves()) : 4;
    for (int i = 0; i < n; ++i) {
      const double angle = Uniform(rng, 0, 2 * kPi);
      const double wavelength = relief.wavelength_m() * Uniform(rng, 0.6, 1.4);
      const double k = 2 * kPi / wavelength;
      world.waves_.push_back({k * std::cos(angle), k * std::sin(angle), Uniform(rng, 0, 2 * kPi),
                              relief.amplitude_m() / n});
    }
  }

  // Rocks: ids, defaults, and their centres set on the ground they sit in.
  std::mt19937_64 look_rng(SubSeed(w.random().seed(), 4));
  std::uint32_t next_id = 1;
  for (const auto& r : w.rocks()) next_id = std::max(next_id, r.id() + 1);
  for (auto& r : *w.mutable_rocks()) {
    if (r.id() == 0) r.set_id(next_id++);
    if (r.albedo() <= 0.0) r.set_albedo(Uniform(look_rng, 0.2, 0.6));
    if (r.texture_scale_m() <= 0.0) {
      r.set_texture_scale_m(std::max(0.004, std::min(r.radius_x_m(), r.radius_y_m()) * Uniform(look_rng, 0.15, 0.4)));
    }
    if (r.texture_seed() == 0) r.set_texture_seed(SubSeed(w.random().seed() + r.id(), 5));
  }
  std::vector<std::uint32_t> seen;
  for (const auto& r : w.rocks()) {
    if (std::find(seen.begin(), seen.end(), r.id()) != seen.end()) {
      return Status::Error("rock id " + std::to_string(r.id()) + " is used twice");
    }
    seen.push_back(r.id());
  }
  for (const auto& r : w.rocks()) {
    RockModel m;
    m.id = r.id();
    m.radii_m = {r.radius_x_m(), r.radius_y_m(), r.radius_z_m()};
    m.center_m = {r.x_m(), r.y_m(), world.GroundHeight(r.x_m(), r.y_m()) - r.embed_m() + r.radius_z_m()};
    m.yaw_rad = DegToRad(r.yaw_deg());
    m.sample = r.sample();
    m.albedo = r.albedo();
    m.texture_scale_m = r.texture_scale_m();
    m.texture_seed = r.texture_seed();
    world.rocks_.push_back(m);
  }
  world.BuildGrid();
  return world;
}

void SimWorld::BuildGrid() {
  grid_cols_ = std::max(1, static_cast<int>(std::ceil(size_x_m() / grid_cell_m_)));
  grid_rows_ = std::max(1, static_cast<int>(std::ceil(size_y_m() / grid_cell_m_)));
  grid_.assign(static_cast<std::size_t>(grid_cols_) * grid_rows_, {});
  for (int i = 0; i < static_cast<int>(rocks_.size()); ++i) {
    const RockModel& r = rocks_[i];
    const double rad = r.footprint_radius_m();
    // Clamped before the cast: a rock listed far outside the yard must not overflow an int.
    const auto cell = [this](double v_m, int count) {
      return static_cast<int>(std::clamp(std::floor(v_m / grid_cell_m_), 0.0, static_cast<double>(count - 1)));
    };
    const int c0 = cell(r.center_m.x() - rad, grid_cols_), c1 = cell(r.center_m.x() + rad, grid_cols_);
    const int r0 = cell(r.center_m.y() - rad, grid_rows_), r1 = cell(r.center_m.y() + rad, grid_rows_);
    for (int row = r0; row <= r1; ++row) {
      for (int col = c0; col <= c1; ++col) grid_[row * grid_cols_ + col].push_back(i);
    }
  }
}

Pose2 SimWorld::start_pose() const {
  return {spec_.start_x_m(), spec_.start_y_m(), DegToRad(spec_.start_yaw_deg())};
}

double SimWorld::GroundHeight(double x, double y) const {
  double h = 0.0;
  for (const Wave& w : waves_) h += w.amplitude * std::sin(w.kx * x + w.ky * y + w.phase);
  for (const auto& pit : spec_.pits()) {
    const double d2 = ((x - pit.x_m()) * (x - pit.x_m()) + (y - pit.y_m()) * (y - pit.y_m())) /
                      (pit.radius_m() * pit.radius_m());
    if (d2 < 1.0) h -= pit.depth_m() * (1.0 - d2) * (1.0 - d2);  // a smooth bowl
  }
  return h;
}

Eigen::Vector3d SimWorld::GroundNormal(double x, double y) const {
  constexpr double kH = 0.005;
  const double dzdx = (GroundHeight(x + kH, y) - GroundHeight(x - kH, y)) / (2 * kH);
  const double dzdy = (GroundHeight(x, y + kH) - GroundHeight(x, y - kH)) / (2 * kH);
  return Eigen::Vector3d(-dzdx, -dzdy, 1.0).normalized();
}

double SimWorld::Softness(double x, double y) const {
  double softness = spec_.base_softness();
  // Patches blend into their surroundings over their outer fifth, so slip changes gradually.
  for (const auto& patch : spec_.soils()) {
    const double d = std::hypot(x - patch.x_m(), y - patch.y_m()) / patch.radius_m();
    if (d >= 1.0) continue;
    const double weight = d < 0.8 ? 1.0 : (1.0 - d) / 0.2;
    softness = softness + weight * (patch.softness() - softness);
  }
  return std::clamp(softness, 0.0, 1.0);
}

double SimWorld::SurfaceHeight(double x, double y, std::uint32_t* rock_id) const {
  double best = GroundHeight(x, y);
  std::uint32_t id = 0;
  // Compared as doubles first: a point far outside (or NaN) must not overflow the int cast.
  const double col_f = x / grid_cell_m_, row_f = y / grid_cell_m_;
  if (col_f >= 0.0 && row_f >= 0.0 && col_f < grid_cols_ && row_f < grid_rows_) {
    const int col = static_cast<int>(col_f), row = static_cast<int>(row_f);
    for (int i : grid_[row * grid_cols_ + col]) {
      const double top = rocks_[i].TopAt(x, y);
      if (top > best) {
        best = top;
        id = rocks_[i].id;
      }
    }
  }
  if (rock_id) *rock_id = id;
  return best;
}

const RockModel* SimWorld::FindRock(std::uint32_t id) const {
  for (const auto& r : rocks_) {
    if (r.id == id) return &r;
  }
  return nullptr;
}

std::vector<const RockModel*> SimWorld::RocksNear(double x, double y, double radius) const {
  std::vector<const RockModel*> out;
  const int c0 = std::clamp(static_cast<int>(std::floor((x - radius) / grid_cell_m_)), 0, grid_cols_ - 1);
  const int c1 = std::clamp(static_cast<int>(std::floor((x + radius) / grid_cell_m_)), 0, grid_cols_ - 1);
  const int r0 = std::clamp(static_cast<int>(std::floor((y - radius) / grid_cell_m_)), 0, grid_rows_ - 1);
  const int r1 = std::clamp(static_cast<int>(std::floor((y + radius) / grid_cell_m_)), 0, grid_rows_ - 1);
  std::vector<int> indices;
  for (int row = r0; row <= r1; ++row) {
    for (int col = c0; col <= c1; ++col) {
      for (int i : grid_[row * grid_cols_ + col]) indices.push_back(i);
    }
  }
  std::sort(indices.begin(), indices.end());
  indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
  for (int i : indices) {
    const RockModel& r = rocks_[i];
    if (std::hypot(r.center_m.x() - x, r.center_m.y() - y) <= radius + r.footprint_radius_m()) out.push_back(&r);
  }
  return out;
}

bool SimWorld::RemoveRock(std::uint32_t id) {
  auto it = std::find_if(rocks_.begin(), rocks_.end(), [&](const RockModel& r) { return r.id == id; });
  if (it == rocks_.end()) return false;
  rocks_.erase(it);
  auto* list = spec_.mutable_rocks();
  for (int i = 0; i < list->size(); ++i) {
    if (list->Get(i).id() == id) {
      list->DeleteSubrange(i, 1);
      break;
    }
  }
  BuildGrid();
  return true;
}

Eigen::Vector3d SimWorld::SunDirection() const {
  const double az = DegToRad(spec_.sun().azimuth_deg()), el = DegToRad(spec_.sun().elevation_deg());
  return {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
}

}  // namespace rover
