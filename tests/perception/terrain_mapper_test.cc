#include "rover_server/perception/terrain_mapper.h"

#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/options/options_loader.h"

namespace rover {
namespace {

// Soil (faint fine noise) with a coarse, high-contrast textured block standing 12 px nearer
// (disparity 20 on a background of 8): the situation of thesis figs. 3.4-3.8 in miniature.
struct SyntheticPair {
  cv::Mat left, right;
  cv::Rect rock;
};

SyntheticPair MakePair() {
  const int w = 256, h = 243;
  cv::Mat soil(h, w, CV_8UC1);
  cv::RNG rng(11);
  rng.fill(soil, cv::RNG::NORMAL, 128, 2);
  cv::Mat rock_texture(h, w, CV_8UC1);
  rng.fill(rock_texture, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(rock_texture, rock_texture, cv::Size(0, 0), 1.0);
  cv::normalize(rock_texture, rock_texture, 30, 230, cv::NORM_MINMAX);
  SyntheticPair p;
  p.rock = cv::Rect(100, 110, 60, 50);
  auto compose = [&](int soil_shift, int rock_shift) {
    cv::Mat out(h, w, CV_8UC1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int xs = std::clamp(x + soil_shift, 0, w - 1), xr = std::clamp(x + rock_shift, 0, w - 1);
        out.at<unsigned char>(y, x) = p.rock.contains({xr, y}) ? rock_texture.at<unsigned char>(y, xr)
                                                                : soil.at<unsigned char>(y, xs);
      }
    return out;
  };
  p.left = compose(0, 0);
  p.right = compose(8, 20);  // right(x) shows left(x + d): disparity 8 on soil, 20 on the rock
  return p;
}

proto::TerrainMapOptions RectifiedOptions(std::uint32_t final_step) {
  proto::TerrainMapOptions o = RectifiedPairOptions();
  o.set_final_step_px(final_step);
  return o;
}

TEST(TerrainMapperTest, PointsLandOnTheTexturedRockNotOnTheSoil) {
  const SyntheticPair p = MakePair();
  auto mapper = TerrainMapper::Create(RectifiedOptions(4));
  ASSERT_TRUE(mapper.ok()) << mapper.status().message();
  const RectifiedGeometry geometry;
  auto map = mapper->Compute(p.left, p.right, geometry, {});
  ASSERT_TRUE(map.ok()) << map.status().message();
  ASSERT_GT(map->points.size(), 50u);
  // Points more than a window from the rock's edge are classified: on the rock they must show
  // its disparity, on the soil the soil's. Few may be on the soil at all ("no range on the plain").
  const cv::Rect interior(p.rock.x + 4, p.rock.y + 4, p.rock.width - 8, p.rock.height - 8);
  const cv::Rect near_rock(p.rock.x - 12, p.rock.y - 12, p.rock.width + 24, p.rock.height + 24);
  int on_soil = 0, classified = 0, correct = 0;
  for (const TerrainPoint& pt : map->points) {
    const cv::Point at(static_cast<int>(pt.u), static_cast<int>(pt.v));
    if (interior.contains(at)) {
      ++classified;
      correct += std::abs(pt.disparity() - 20.0f) < 0.5f;
    } else if (!near_rock.contains(at)) {
      ++on_soil;
      ++classified;
      correct += std::abs(pt.disparity() - 8.0f) < 0.5f;
    }
  }
  EXPECT_LT(on_soil, static_cast<int>(0.05 * map->points.size()));
  EXPECT_GT(correct, static_cast<int>(0.95 * classified));
}

TEST(TerrainMapperTest, EachLevelHalvesTheStepAndRefinesOnlyAroundPoints) {
  const SyntheticPair p = MakePair();
  auto mapper = TerrainMapper::Create(RectifiedOptions(2));
  auto map = mapper->Compute(p.left, p.right, RectifiedGeometry(), {});
  ASSERT_TRUE(map.ok());
  ASSERT_EQ(map->levels.size(), 4u);
  const int steps[] = {16, 8, 4, 2};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(map->levels[i].step_px, steps[i]);
  // Level 16 examines the whole grid; later levels only the neighbourhoods of dangerous points.
  EXPECT_EQ(map->levels[0].examined, 16 * 15);
  for (int i = 1; i < 4; ++i) {
    EXPECT_LE(map->levels[i].examined, 8 * map->levels[i - 1].dangerous);
    EXPECT_GT(map->levels[i].matched, map->levels[i - 1].matched);
  }
  for (const TerrainPoint& pt : map->points) {
    EXPECT_TRUE(pt.step_px == 16 || pt.step_px == 8 || pt.step_px == 4 || pt.step_px == 2);
  }
}

TEST(TerrainMapperTest, PseudoCodeReachRefinesTwiceAsFarAsTheProse) {
  // The prose's (step)^2 area holds the 8 neighbours at half the step; the pseudo-code's
  // +- step holds 24, reaching points a whole coarse step away.
  const SyntheticPair p = MakePair();
  proto::TerrainMapOptions prose = RectifiedOptions(4);
  proto::TerrainMapOptions pseudo = prose;
  pseudo.set_refine_full_step_reach(true);
  auto a = TerrainMapper::Create(prose)->Compute(p.left, p.right, RectifiedGeometry(), {});
  auto b = TerrainMapper::Create(pseudo)->Compute(p.left, p.right, RectifiedGeometry(), {});
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->levels.size(), b->levels.size());
  EXPECT_EQ(a->levels[0].matched, b->levels[0].matched);
  EXPECT_LE(b->levels[1].examined, 24 * b->levels[0].dangerous);
  EXPECT_GT(b->levels[1].examined, a->levels[1].examined);
  EXPECT_GT(b->points.size(), a->points.size());
}

TEST(TerrainMapperTest, ReusedMapAndMapperGiveTheSameMapAsFreshOnes) {
  // A second frame computed over the first's map and scratch must carry nothing over: the same
  // points as a fresh mapper gives, even when the first frame was bigger.
  const SyntheticPair p = MakePair();
  cv::Mat small_left = p.left(cv::Rect(0, 0, 200, 180)).clone(), small_right = p.right(cv::Rect(0, 0, 200, 180)).clone();
  auto reused = TerrainMapper::Create(RectifiedOptions(2));
  TerrainMap map;
  ASSERT_TRUE(reused->Compute(p.left, p.right, RectifiedGeometry(), {}, &map).ok());
  const std::size_t first_points = map.points.size();
  ASSERT_TRUE(reused->Compute(small_left, small_right, RectifiedGeometry(), {}, &map).ok());
  auto fresh = TerrainMapper::Create(RectifiedOptions(2))->Compute(small_left, small_right, RectifiedGeometry(), {});
  ASSERT_TRUE(fresh.ok());
  EXPECT_NE(first_points, fresh->points.size());
  EXPECT_EQ(map.width, 200);
  ASSERT_EQ(map.points.size(), fresh->points.size());
  ASSERT_EQ(map.levels.size(), fresh->levels.size());
  EXPECT_EQ(map.interesting_uv, fresh->interesting_uv);
  for (std::size_t i = 0; i < map.points.size(); ++i) {
    EXPECT_EQ(map.points[i].u, fresh->points[i].u);
    EXPECT_EQ(map.points[i].v, fresh->points[i].v);
    EXPECT_EQ(map.points[i].u_right, fresh->points[i].u_right);
  }
}

TEST(TerrainMapperTest, DangerRuleStopsRefinementOfFarPoints) {
  const SyntheticPair p = MakePair();
  auto mapper = TerrainMapper::Create(RectifiedOptions(1));
  DangerRule far_only;
  far_only.min_disparity_px = 25.0;  // the rock at 20 px is "too far" to refine
  auto map = mapper->Compute(p.left, p.right, RectifiedGeometry(), far_only);
  ASSERT_TRUE(map.ok());
  EXPECT_EQ(map->levels.size(), 1u);
  EXPECT_EQ(map->levels[0].dangerous, 0);
}

TEST(TerrainMapperTest, MetricGeometryGivesPointsWithRangeAndSigma) {
  const SyntheticPair p = MakePair();
  auto mapper = TerrainMapper::Create(RectifiedOptions(4));
  const RectifiedGeometry geometry(200.0, 0.10, 128.0, 121.0);  // f 200 px, 10 cm baseline
  DangerRule danger;
  danger.max_range_m = 1.5;
  auto map = mapper->Compute(p.left, p.right, geometry, danger);
  ASSERT_TRUE(map.ok());
  ASSERT_FALSE(map->points.empty());
  for (const TerrainPoint& pt : map->points) {
    ASSERT_TRUE(pt.has_xyz);
    EXPECT_TRUE(pt.p_left_m.allFinite());
    EXPECT_NEAR(pt.p_left_m.z(), 200.0 * 0.10 / pt.disparity(), 1e-4);
    EXPECT_GT(pt.range_sigma_m, 0.0f);
  }
}

TEST(TerrainMapperTest, BadInputIsAnErrorAndTextureIsNotRequired) {
  auto mapper = TerrainMapper::Create(RectifiedOptions(4));
  const RectifiedGeometry geometry;
  cv::Mat a(100, 100, CV_8UC1, cv::Scalar(10)), b(100, 90, CV_8UC1, cv::Scalar(10));
  EXPECT_NE(mapper->Compute(a, b, geometry, {}).status().message().find("differ in size"), std::string::npos);
  cv::Mat color(100, 100, CV_8UC3), wide(100, 100, CV_16UC1);
  EXPECT_NE(mapper->Compute(color, color, geometry, {}).status().message().find("8-bit"), std::string::npos);
  EXPECT_NE(mapper->Compute(wide, wide, geometry, {}).status().message().find("8-bit"), std::string::npos);
  cv::Mat tiny(10, 10, CV_8UC1, cv::Scalar(0));
  EXPECT_NE(mapper->Compute(tiny, tiny, geometry, {}).status().message().find("smaller"), std::string::npos);
  // The flat plain: an empty map, not an error.
  auto empty = mapper->Compute(a, a, geometry, {});
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->points.empty());
}

TEST(TerrainMapperTest, OptionsAreValidated) {
  proto::TerrainMapOptions o = DefaultTerrainMapOptions();
  o.set_final_step_px(3);
  EXPECT_FALSE(TerrainMapper::Create(o).ok());
  o = DefaultTerrainMapOptions();
  o.set_correlation_window(8);
  EXPECT_FALSE(TerrainMapper::Create(o).ok());
  o = DefaultTerrainMapOptions();
  o.clear_ground_patch_fractions();
  EXPECT_FALSE(TerrainMapper::Create(o).ok());
  // The epipolar refinement: a shift limit is required, and the iterations are bounded.
  o = DefaultTerrainMapOptions();
  o.set_epipolar_refine_iterations(8);
  o.set_epipolar_refine_max_shift_px(0.0);
  EXPECT_FALSE(TerrainMapper::Create(o).ok());
  o.set_epipolar_refine_max_shift_px(1.5);
  EXPECT_TRUE(TerrainMapper::Create(o).ok());
  o.set_epipolar_refine_iterations(1000000);
  EXPECT_FALSE(TerrainMapper::Create(o).ok());
  o = DefaultTerrainMapOptions();
  o.set_ground_max_texture(-0.1);
  EXPECT_FALSE(TerrainMapper::Create(o).ok());
}

// Points on the soil just outside the rock whose disparity is the rock's: "fattening", a window
// straddling the outline matched through its rock half.
int FattenedPoints(const TerrainMap& map, const cv::Rect& rock) {
  const cv::Rect band(rock.x - 4, rock.y - 4, rock.width + 8, rock.height + 8);
  int fattened = 0;
  for (const TerrainPoint& pt : map.points) {
    const cv::Point at(static_cast<int>(std::lround(pt.u)), static_cast<int>(std::lround(pt.v)));
    if (band.contains(at) && !rock.contains(at) && std::abs(pt.disparity() - 20.0f) < 1.0f) ++fattened;
  }
  return fattened;
}

int PointsInside(const TerrainMap& map, const cv::Rect& r) {
  int n = 0;
  for (const TerrainPoint& pt : map.points) {
    n += r.contains(cv::Point(static_cast<int>(std::lround(pt.u)), static_cast<int>(std::lround(pt.v))));
  }
  return n;
}

TEST(TerrainMapperTest, HalfWindowCheckRemovesFattenedSoilPointsAndKeepsTheRock) {
  // Soil with texture of its own (sigma 6) so that its half of a straddling window has evidence.
  SyntheticPair p = MakePair();
  cv::RNG rng(5);
  cv::Mat soil_noise(p.left.size(), CV_8UC1);
  rng.fill(soil_noise, cv::RNG::NORMAL, 128, 6);
  const int w = p.left.cols;
  for (int y = 0; y < p.left.rows; ++y)
    for (int x = 0; x < w; ++x) {
      if (!p.rock.contains({x, y})) p.left.at<unsigned char>(y, x) = soil_noise.at<unsigned char>(y, x);
      const int xr = std::min(w - 1, x + 20), xs = std::min(w - 1, x + 8);
      if (!p.rock.contains({xr, y})) p.right.at<unsigned char>(y, x) = soil_noise.at<unsigned char>(y, xs);
    }
  proto::TerrainMapOptions thesis = RectifiedOptions(2);
  proto::TerrainMapOptions checked = thesis;
  checked.set_half_window_min_score(0.5);
  auto a = TerrainMapper::Create(thesis)->Compute(p.left, p.right, RectifiedGeometry(), {});
  auto b = TerrainMapper::Create(checked)->Compute(p.left, p.right, RectifiedGeometry(), {});
  ASSERT_TRUE(a.ok() && b.ok());
  const cv::Rect interior(p.rock.x + 4, p.rock.y + 4, p.rock.width - 8, p.rock.height - 8);
  ASSERT_GT(FattenedPoints(*a, p.rock), 10);  // the thesis's window does fatten the rock
  EXPECT_LT(FattenedPoints(*b, p.rock), FattenedPoints(*a, p.rock) / 5);
  EXPECT_GT(PointsInside(*b, interior), 0.9 * PointsInside(*a, interior));
}

TEST(TerrainMapperTest, TextureCentroidPlacementPutsFattenedPointsBackOnTheRock) {
  // Faint soil (sigma 2): the half-window check cannot veto a straddling window there, since the
  // soil half carries no evidence; the soil pixel's depth is unknowable and the rock's texture is
  // what the window measured.
  const SyntheticPair p = MakePair();
  proto::TerrainMapOptions thesis = RectifiedOptions(2);
  proto::TerrainMapOptions placed = thesis;
  placed.set_place_at_texture_centroid(true);
  auto a = TerrainMapper::Create(thesis)->Compute(p.left, p.right, RectifiedGeometry(), {});
  auto b = TerrainMapper::Create(placed)->Compute(p.left, p.right, RectifiedGeometry(), {});
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_GT(FattenedPoints(*a, p.rock), 20);  // the thesis's window fattens the rock
  // A window whose only texture is the outline (and the faint soil beyond it) puts its point on
  // the outline or a fraction of a pixel past it, which rounds to either side: judge the placed
  // points by their subpixel position against the rock's area (pixel centres, so it spans
  // x - 0.5 to x + width - 0.5) widened by half a pixel. The thesis's fattened points are all a
  // pixel or more beyond it.
  int outside = 0;
  const cv::Rect2f area(p.rock.x - 1.0f, p.rock.y - 1.0f, p.rock.width + 1.0f, p.rock.height + 1.0f);
  for (const TerrainPoint& pt : b->points) {
    const bool on_rock_depth = std::abs(pt.disparity() - 20.0f) < 1.0f;
    outside += on_rock_depth && !area.contains(cv::Point2f(pt.u, pt.v));
  }
  EXPECT_LT(outside, FattenedPoints(*a, p.rock) / 10);
  // Moving a point does not drop it: the same matches, the same disparities.
  ASSERT_EQ(b->points.size(), a->points.size());
  for (std::size_t i = 0; i < a->points.size(); ++i) {
    EXPECT_NEAR(b->points[i].disparity(), a->points[i].disparity(), 1e-4);
    EXPECT_LE(std::abs(b->points[i].u - a->points[i].u), 3.5f);  // half the 7x7 window, to a difference's midpoint
    EXPECT_LE(std::abs(b->points[i].v - a->points[i].v), 3.5f);
  }
}

TEST(TerrainMapperTest, PeakSharpnessRejectsMatchesOnHorizontallySmoothTexture) {
  // The same rock, its texture smeared along the rows: the score peaks broadly along the search
  // line and the option drops it, where the crisp rock keeps its points.
  const SyntheticPair crisp = MakePair();
  SyntheticPair smooth = MakePair();
  for (cv::Mat* image : {&smooth.left, &smooth.right}) {
    cv::Mat blurred;
    cv::GaussianBlur(*image, blurred, cv::Size(0, 0), 5.0, 0.3);
    const cv::Rect rock_in_image = image == &smooth.left ? smooth.rock : smooth.rock - cv::Point(20, 0);
    const cv::Rect inner(rock_in_image.x + 6, rock_in_image.y, rock_in_image.width - 12, rock_in_image.height);
    blurred(inner).copyTo((*image)(inner));
  }
  proto::TerrainMapOptions o = RectifiedOptions(4);
  o.set_min_peak_sharpness(0.1);
  const cv::Rect interior(crisp.rock.x + 8, crisp.rock.y + 4, crisp.rock.width - 16, crisp.rock.height - 8);
  auto on_crisp = TerrainMapper::Create(o)->Compute(crisp.left, crisp.right, RectifiedGeometry(), {});
  auto on_smooth = TerrainMapper::Create(o)->Compute(smooth.left, smooth.right, RectifiedGeometry(), {});
  auto thesis_smooth = TerrainMapper::Create(RectifiedOptions(4))->Compute(smooth.left, smooth.right, RectifiedGeometry(), {});
  ASSERT_TRUE(on_crisp.ok() && on_smooth.ok() && thesis_smooth.ok());
  EXPECT_GT(PointsInside(*on_crisp, interior), 30);
  EXPECT_GT(PointsInside(*thesis_smooth, interior), 10);  // without the option they are matched
  EXPECT_LT(PointsInside(*on_smooth, interior), PointsInside(*thesis_smooth, interior) / 3);
}

TEST(TerrainMapperTest, RefiningUnmatchedInterestingPointsMapsARockWhoseCoarsePointsFail) {
  // Flat 9x9 patches on the rock at every Level-16 grid point: their 7x7 windows have no variance
  // and never match, so the thesis never refines the rock; the option refines around them and
  // the Level-8 neighbours, off the patches, match.
  SyntheticPair p = MakePair();
  const int step = 16;
  for (int v = step / 2; v < p.left.rows; v += step)
    for (int u = step / 2; u < p.left.cols; u += step) {
      if (!p.rock.contains({u, v})) continue;
      p.left(cv::Rect(u - 4, v - 4, 9, 9)).setTo(cv::Scalar(128));
      p.right(cv::Rect(u - 4 - 20, v - 4, 9, 9)).setTo(cv::Scalar(128));
    }
  proto::TerrainMapOptions thesis = RectifiedOptions(4);
  proto::TerrainMapOptions blind = thesis;
  blind.set_refine_unmatched_interesting(true);
  auto a = TerrainMapper::Create(thesis)->Compute(p.left, p.right, RectifiedGeometry(), {});
  auto b = TerrainMapper::Create(blind)->Compute(p.left, p.right, RectifiedGeometry(), {});
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_GT(PointsInside(*b, p.rock), 3 * PointsInside(*a, p.rock)) << PointsInside(*a, p.rock);
  int correct = 0;
  for (const TerrainPoint& pt : b->points) {
    if (p.rock.contains(cv::Point(static_cast<int>(pt.u), static_cast<int>(pt.v)))) correct += std::abs(pt.disparity() - 20.0f) < 0.5f;
  }
  EXPECT_GT(correct, 0.95 * PointsInside(*b, p.rock));
}

TEST(TerrainMapperTest, InheritedInterestSkipsTheTestOnlyAtTheFineLevels) {
  const SyntheticPair p = MakePair();
  proto::TerrainMapOptions thesis = RectifiedOptions(1);
  proto::TerrainMapOptions inherit = thesis;
  inherit.set_inherit_interest_below_step_px(4);
  auto a = TerrainMapper::Create(thesis)->Compute(p.left, p.right, RectifiedGeometry(), {});
  auto b = TerrainMapper::Create(inherit)->Compute(p.left, p.right, RectifiedGeometry(), {});
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->levels.size(), 5u);
  ASSERT_EQ(b->levels.size(), 5u);
  for (int i = 0; i < 3; ++i) {  // steps 16, 8, 4: tested as the thesis tests them
    EXPECT_EQ(b->levels[i].interesting, a->levels[i].interesting);
    EXPECT_EQ(b->levels[i].matched, a->levels[i].matched);
  }
  for (int i = 3; i < 5; ++i) {  // steps 2, 1: every scheduled candidate goes on to correlation
    EXPECT_EQ(b->levels[i].interesting, b->levels[i].examined);
    EXPECT_GE(b->levels[i].matched, a->levels[i].matched);
  }
  const cv::Rect interior(p.rock.x + 4, p.rock.y + 4, p.rock.width - 8, p.rock.height - 8);
  int inside = 0, correct = 0;
  for (const TerrainPoint& pt : b->points) {
    if (!interior.contains(cv::Point(static_cast<int>(pt.u), static_cast<int>(pt.v)))) continue;
    ++inside;
    correct += std::abs(pt.disparity() - 20.0f) < 0.5f;
  }
  EXPECT_GT(correct, 0.95 * inside);
}

// A map point at (u, v) matched along its row at this disparity (no 3-D point).
void AddRowPoint(TerrainMap* map, int u, int v, float disparity) {
  TerrainPoint pt;
  pt.u = static_cast<float>(u);
  pt.v = static_cast<float>(v);
  pt.u_right = pt.u - disparity;
  pt.v_right = pt.v;
  map->points.push_back(pt);
}

TEST(TerrainMapperTest, ConsistencyFilterDropsAPointThatDisagreesWithItsNeighbours) {
  TerrainMap map;
  map.width = 40;
  map.height = 40;
  auto add = [&](int u, int v, float disparity) { AddRowPoint(&map, u, v, disparity); };
  for (int v = 10; v <= 20; v += 2)
    for (int u = 10; u <= 20; u += 2) add(u, v, u == 14 && v == 14 ? 16.0f : 10.0f + 0.05f * u);
  add(35, 35, 3.0f);  // alone: nothing to disagree with
  const std::size_t before = map.points.size();
  ConsistencyRule rule;
  rule.radius_px = 4.0;
  rule.max_deviation = 0.1;
  DropInconsistentPoints(rule, &map);
  ASSERT_EQ(map.points.size(), before - 1);
  for (const TerrainPoint& pt : map.points) EXPECT_FALSE(pt.u == 14.0f && pt.v == 14.0f);
  EXPECT_EQ(map.points.back().u, 35.0f);
}

TEST(TerrainMapperTest, ConsistencySupportKeepsASmallRockTheMedianWouldDrop) {
  // A small rock (four points at disparity 20) in a field of soil points (disparity 8): every one
  // of its points has more soil than rock within the radius, so the median calls it soil.
  TerrainMap map;
  map.width = 60;
  map.height = 60;
  auto add = [&](int u, int v, float disparity) { AddRowPoint(&map, u, v, disparity); };
  for (int v = 10; v <= 30; v += 2)
    for (int u = 10; u <= 30; u += 2) add(u, v, (u == 20 || u == 22) && (v == 20 || v == 22) ? 20.0f : 8.0f);
  add(40, 40, 8.0f);
  add(42, 40, 8.0f);
  add(41, 41, 30.0f);  // an isolated mismatch among soil
  auto survivors = [&](TerrainMap m, int min_support) {
    ConsistencyRule rule;
    rule.radius_px = 6.0;
    rule.max_deviation = 0.1;
    rule.min_support = min_support;
    DropInconsistentPoints(rule, &m);
    int rock = 0, mismatch = 0;
    for (const TerrainPoint& pt : m.points) {
      rock += pt.disparity() == 20.0f;
      mismatch += pt.disparity() == 30.0f;
    }
    return std::make_pair(rock, mismatch);
  };
  const auto [median_rock, median_mismatch] = survivors(map, 0);
  const auto [support_rock, support_mismatch] = survivors(map, 2);
  EXPECT_EQ(median_rock, 0);   // the median drops the whole rock
  EXPECT_EQ(support_rock, 4);  // three companions each keep it
  EXPECT_EQ(median_mismatch, 0);
  EXPECT_EQ(support_mismatch, 0);  // the mismatch has no company either way
}

TEST(TerrainMapperTest, ConsistencyIsolatedRadiusJudgesPointsTheMedianCannot) {
  // Points 8 px apart (a coarse level's lattice): within the 6 px radius each has no neighbour,
  // so the median judges none of them. A mismatch among them, a point that agrees with the
  // lattice around it, and a lone pebble far from everything.
  TerrainMap map;
  map.width = 80;
  map.height = 80;
  auto add = [&](int u, int v, float disparity) { AddRowPoint(&map, u, v, disparity); };
  for (int v = 8; v <= 40; v += 8)
    for (int u = 8; u <= 40; u += 8) add(u, v, u == 24 && v == 24 ? 30.0f : 10.0f + 0.02f * u);
  add(70, 70, 25.0f);  // the pebble: nothing within 12 px
  ConsistencyRule rule;
  rule.radius_px = 6.0;
  rule.max_deviation = 0.05;
  rule.min_support = 2;
  auto has = [](const TerrainMap& m, float u, float v) {
    for (const TerrainPoint& pt : m.points)
      if (pt.u == u && pt.v == v) return true;
    return false;
  };
  TerrainMap before = map;
  DropInconsistentPoints(rule, &before);
  EXPECT_EQ(before.points.size(), map.points.size());  // off: every lone point kept, as before
  rule.isolated_radius_px = 12.0;
  rule.isolated_max_deviation = 0.1;
  DropInconsistentPoints(rule, &map);
  EXPECT_FALSE(has(map, 24, 24));  // the mismatch: its four neighbours 8 px away all disagree
  EXPECT_TRUE(has(map, 16, 24));   // its neighbours, whose own neighbours agree, stay
  EXPECT_TRUE(has(map, 70, 70));   // the pebble has nothing to disagree with
  EXPECT_EQ(map.points.size(), before.points.size() - 1);
  // The rule is validated: it widens the consistency radius, so it needs one and must exceed it.
  proto::TerrainMapOptions o = DefaultTerrainMapOptions();
  o.set_consistency_isolated_radius_px(12.0);
  EXPECT_FALSE(TerrainMapper::Create(o).ok());
  o.set_consistency_radius_px(12.0);
  EXPECT_FALSE(TerrainMapper::Create(o).ok());
  o.set_consistency_radius_px(6.0);
  EXPECT_TRUE(TerrainMapper::Create(o).ok());
}

TEST(TerrainMapperTest, PointsFarBelowTheWheelPlaneNearbyAreDropped) {
  // The rover's camera 0.36 m up, looking 20 degrees down (the simulated mount): a point on the
  // ground 1 m ahead, one 0.5 m below it there (a match of a pixel whose partner left the right
  // image), one 0.1 m below (a dip the margin allows), and one 0.5 m below but 4 m away.
  Eigen::Isometry3d T_rover_left = Eigen::Isometry3d::Identity();
  T_rover_left.linear() << 0, -0.34202, 0.93969, -1, 0, 0, 0, -0.93969, -0.34202;
  T_rover_left.translation() = Eigen::Vector3d(0.28, 0.05, 0.36);
  TerrainMap map;
  map.width = map.height = 100;
  auto add = [&](double x, double z) {
    TerrainPoint p;
    p.has_xyz = true;
    p.p_left_m = (T_rover_left.inverse() * Eigen::Vector3d(x, 0.0, z)).cast<float>();
    map.points.push_back(p);
  };
  add(1.0, 0.0);
  add(1.0, -0.5);
  add(1.0, -0.1);
  add(4.0, -0.5);
  DropPointsBelowWheelPlane(T_rover_left, 0.2, 1.5, &map);
  ASSERT_EQ(map.points.size(), 3u);
  for (const TerrainPoint& p : map.points) {
    const Eigen::Vector3d q = T_rover_left * p.p_left_m.cast<double>();
    EXPECT_FALSE(q.x() < 2.0 && q.z() < -0.2) << q.transpose();
  }
  // Validated: the margin needs a range to hold over.
  proto::TerrainMapOptions o = DefaultTerrainMapOptions();
  o.set_max_below_wheel_plane_m(0.2);
  EXPECT_FALSE(TerrainMapper::Create(o).ok());
  o.set_max_below_wheel_plane_range_m(1.5);
  EXPECT_TRUE(TerrainMapper::Create(o).ok());
  // A rectified pair knows no mount, so the option cannot act there.
  Eigen::Isometry3d mount;
  EXPECT_FALSE(RectifiedGeometry(500.0, 0.1).LeftCameraMount(&mount));
}

TEST(TerrainMapperTest, GrowthMapsWeakMatchesNextToGoodOnesWithTheirDisparity) {
  // The right image is noisier on the right half of the rock, so scores there fall below the
  // thesis's 0.80 but mostly stay above 0.5. Growth finds that half from the clean one, with the
  // rock's disparity, and adds nothing off the rock.
  SyntheticPair p = MakePair();
  cv::RNG rng(21);
  // Noise as strong as the texture: a score of about 1 / sqrt(2) = 0.71.
  cv::Scalar mean, texture_sd;
  cv::meanStdDev(p.left(p.rock), mean, texture_sd);
  cv::Mat noise(p.left.size(), CV_16SC1);
  rng.fill(noise, cv::RNG::NORMAL, 0, texture_sd[0]);
  const cv::Rect noisy_in_right(p.rock.x + p.rock.width / 2 - 20, p.rock.y, p.rock.width / 2, p.rock.height);
  for (int y = noisy_in_right.y; y < noisy_in_right.br().y; ++y)
    for (int x = noisy_in_right.x; x < noisy_in_right.br().x; ++x) {
      auto& px = p.right.at<unsigned char>(y, x);
      px = cv::saturate_cast<unsigned char>(px + noise.at<short>(y, x));
    }
  // Both refine around failed coarse points, so the noisy half is examined at the last level.
  proto::TerrainMapOptions thesis = RectifiedOptions(4);
  thesis.set_refine_unmatched_interesting(true);
  proto::TerrainMapOptions grown = thesis;
  grown.set_grow_disparity_radius_px(1.0);
  grown.set_grow_correlation_threshold(0.5);
  auto a = TerrainMapper::Create(thesis)->Compute(p.left, p.right, RectifiedGeometry(), {});
  auto b = TerrainMapper::Create(grown)->Compute(p.left, p.right, RectifiedGeometry(), {});
  ASSERT_TRUE(a.ok() && b.ok());
  const cv::Rect noisy(noisy_in_right.x + 20 + 4, noisy_in_right.y + 4, noisy_in_right.width - 8,
                       noisy_in_right.height - 8);
  EXPECT_GT(PointsInside(*b, noisy), 3 * PointsInside(*a, noisy) + 10) << PointsInside(*a, noisy);
  EXPECT_EQ(b->levels.back().grown, static_cast<int>(b->points.size() - a->points.size()));
  // The grown points are the ones after a's: near the rock (growth starts from its points) and
  // each at the depth of what it sees, the rock's inside the rock and the rock's or the soil's
  // (8) at its outline.
  const cv::Rect reach(p.rock.x - 8, p.rock.y - 8, p.rock.width + 16, p.rock.height + 16);
  const cv::Rect inside(p.rock.x + 3, p.rock.y + 3, p.rock.width - 6, p.rock.height - 6);
  for (std::size_t i = a->points.size(); i < b->points.size(); ++i) {
    const TerrainPoint& pt = b->points[i];
    const cv::Point at(static_cast<int>(pt.u), static_cast<int>(pt.v));
    EXPECT_TRUE(reach.contains(at)) << pt.u << "," << pt.v;
    const float d = pt.disparity();
    if (inside.contains(at)) {
      EXPECT_NEAR(d, 20.0f, 1.0f) << pt.u << "," << pt.v;
    } else {
      EXPECT_TRUE(std::abs(d - 20.0f) < 1.0f || std::abs(d - 8.0f) < 1.0f) << d << " at " << pt.u << "," << pt.v;
    }
  }
}

// A bright rock (disparity 20) on faint dark soil (disparity 8), its outline 1-2 px outside the
// candidates' lattice of 4 (columns and rows 0 mod 4). In the right image a 3 px band of noise
// rings the rock (what an occluded or re-shadowed strip does): a rim pixel's centred window,
// whose soil columns or rows land in the band, fails; a window shifted onto the rock does not.
SyntheticPair MakeRimPair() {
  const int w = 256, h = 243;
  cv::RNG rng(17);
  cv::Mat soil(h, w, CV_8UC1), rock_texture(h, w, CV_8UC1), band_noise(h, w, CV_8UC1);
  rng.fill(soil, cv::RNG::NORMAL, 60, 2);
  rng.fill(rock_texture, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(rock_texture, rock_texture, cv::Size(0, 0), 1.0);
  cv::normalize(rock_texture, rock_texture, 130, 250, cv::NORM_MINMAX);
  rng.fill(band_noise, cv::RNG::UNIFORM, 0, 256);
  SyntheticPair p;
  p.rock = cv::Rect(103, 111, 56, 50);
  auto compose = [&](int soil_shift, int rock_shift, bool band) {
    const cv::Rect ring(p.rock.x - rock_shift - 3, p.rock.y - 3, p.rock.width + 6, p.rock.height + 6);
    cv::Mat out(h, w, CV_8UC1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int xs = std::clamp(x + soil_shift, 0, w - 1), xr = std::clamp(x + rock_shift, 0, w - 1);
        out.at<unsigned char>(y, x) = p.rock.contains({xr, y}) ? rock_texture.at<unsigned char>(y, xr)
                                      : band && ring.contains({x, y}) ? band_noise.at<unsigned char>(y, x)
                                                                      : soil.at<unsigned char>(y, xs);
      }
    return out;
  };
  p.left = compose(0, 0, false);
  p.right = compose(8, 20, true);
  return p;
}

TEST(TerrainMapperTest, ShiftedWindowsMapTheRocksRimAtTheRocksDepth) {
  const SyntheticPair p = MakeRimPair();
  proto::TerrainMapOptions grown = RectifiedOptions(4);
  grown.set_refine_unmatched_interesting(true);
  grown.set_refine_full_step_reach(true);
  grown.set_left_right_check(true);
  grown.set_left_right_tolerance_px(1.0);
  grown.set_grow_disparity_radius_px(1.0);
  grown.set_grow_correlation_threshold(0.6);
  proto::TerrainMapOptions shifted = grown;
  shifted.set_grow_shifted_window_px(2);
  shifted.set_grow_shifted_min_neighbours(2);
  auto a = TerrainMapper::Create(grown)->Compute(p.left, p.right, RectifiedGeometry(), {});
  auto mapper = TerrainMapper::Create(shifted);
  ASSERT_TRUE(mapper.ok()) << mapper.status().message();
  auto b = mapper->Compute(p.left, p.right, RectifiedGeometry(), {});
  ASSERT_TRUE(a.ok() && b.ok());
  // The rim: rock pixels within 3 px of the outline, where a centred 7x7 window straddles it.
  const cv::Rect inner(p.rock.x + 3, p.rock.y + 3, p.rock.width - 6, p.rock.height - 6);
  auto rim_points = [&](const TerrainMap& map, int* at_rock_depth) {
    int n = 0;
    *at_rock_depth = 0;
    for (const TerrainPoint& pt : map.points) {
      const cv::Point at(static_cast<int>(std::lround(pt.u)), static_cast<int>(std::lround(pt.v)));
      if (!p.rock.contains(at) || inner.contains(at)) continue;
      ++n;
      *at_rock_depth += std::abs(pt.disparity() - 20.0f) < 1.0f;
    }
    return n;
  };
  int a_good = 0, b_good = 0;
  const int a_rim = rim_points(*a, &a_good), b_rim = rim_points(*b, &b_good);
  EXPECT_GE(b_rim, a_rim + 6) << a_rim;
  EXPECT_EQ(b_good - a_good, b_rim - a_rim);  // every rim point added at the rock's depth
  // No soil pixel beside the rock takes its depth: the soil's grey sides with the soil.
  EXPECT_LE(FattenedPoints(*b, p.rock), FattenedPoints(*a, p.rock));
  // The option is validated: it works inside the growth pass only.
  proto::TerrainMapOptions no_growth = shifted;
  no_growth.set_grow_disparity_radius_px(0.0);
  EXPECT_FALSE(TerrainMapper::Create(no_growth).ok());
  proto::TerrainMapOptions too_far = shifted;
  too_far.set_grow_shifted_window_px(6);
  EXPECT_FALSE(TerrainMapper::Create(too_far).ok());
}

TEST(TerrainMapperTest, ShippedPresetsMergeOverTheDefaultsAndValidate) {
  // A terrain-map preset (stereo_*.textproto) that names a field the proto lacks, or sets a value
  // out of range, fails here rather than on the rover.
  int presets = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(ROVER_SOURCE_DIR) + "/deploy/presets")) {
    if (entry.path().extension() != ".textproto" || entry.path().filename().string().rfind("stereo_", 0) != 0) continue;
    proto::TerrainMapOptions o = DefaultTerrainMapOptions();
    const Status merged = MergeTextProtoFile(entry.path().string(), &o);
    ASSERT_TRUE(merged.ok()) << entry.path() << ": " << merged.message();
    EXPECT_TRUE(ValidateTerrainMapOptions(o).ok()) << entry.path();
    ++presets;
  }
  EXPECT_GE(presets, 2);
  proto::TerrainMapOptions sim = DefaultTerrainMapOptions();
  ASSERT_TRUE(MergeTextProtoFile(std::string(ROVER_SOURCE_DIR) + "/deploy/presets/stereo_sim.textproto", &sim).ok());
  EXPECT_TRUE(sim.left_right_check() && sim.refine_unmatched_interesting());
  EXPECT_GT(sim.consistency_radius_px(), 0.0);
}

// The real Middlebury "cones" pair, rectified mode, Level 1, as rover_lab stereo --rectified.
struct ConesResult {
  std::size_t points = 0;
  double bad_fraction = 0.0;
};

ConesResult RunCones(const proto::TerrainMapOptions& options) {
  const std::string dir = std::string(ROVER_TEST_DATA_DIR) + "/middlebury-cones/";
  const cv::Mat left = cv::imread(dir + "left.png", cv::IMREAD_GRAYSCALE);
  const cv::Mat right = cv::imread(dir + "right.png", cv::IMREAD_GRAYSCALE);
  const cv::Mat truth = cv::imread(dir + "disp_left_x4.png", cv::IMREAD_GRAYSCALE);
  auto mapper = TerrainMapper::Create(options);
  auto map = mapper->Compute(left, right, RectifiedGeometry(), {});
  ConesResult r;
  int with_truth = 0, bad = 0;
  for (const TerrainPoint& p : map->points) {
    const int gt = truth.at<unsigned char>(static_cast<int>(p.v), static_cast<int>(p.u));
    if (gt == 0) continue;
    ++with_truth;
    bad += std::abs(p.disparity() - gt / 4.0) > 1.0;
  }
  r.points = map->points.size();
  r.bad_fraction = with_truth ? static_cast<double>(bad) / with_truth : 1.0;
  return r;
}

// Regression pins, not requirements: the thesis asks for no figure on this pair; these are this
// implementation's measurements (`rover_lab stereo --rectified --level 1 --truth
// disp_left_x4.png --truth-scale 4` on tests/data/middlebury-cones) plus a margin.
TEST(TerrainMapperTest, ThesisBaselineOnMiddleburyConesIsAboutStereoBMAccuracy) {
  const ConesResult r = RunCones(RectifiedOptions(1));
  EXPECT_GT(r.points, 100000u);      // pin: measured 112k
  EXPECT_LT(r.bad_fraction, 0.075);  // pin: measured 6.8%; StereoBM 6.4% on the same pair
}

// The accuracy target on the real pair (a requirement): the shipped preset returns at most 3% of
// its points off by more than a pixel (StereoBM: 6.4%); keeping most of the baseline's points is
// a regression pin.
TEST(TerrainMapperTest, ImprovedPresetOnMiddleburyConesIsWithinThreePercent) {
  proto::TerrainMapOptions options = RectifiedOptions(1);
  ASSERT_TRUE(
      MergeTextProtoFile(std::string(ROVER_SOURCE_DIR) + "/deploy/presets/stereo_improved.textproto", &options).ok());
  const ConesResult r = RunCones(options);
  EXPECT_GT(r.points, 85000u);        // pin: measured 88,706
  EXPECT_LE(r.bad_fraction, 0.030);   // requirement: at most 3%; measured 2.83%
}

}  // namespace
}  // namespace rover
