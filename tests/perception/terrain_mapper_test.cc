#include "rover_server/perception/terrain_mapper.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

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

TEST(TerrainMapperTest, ThesisBaselineOnMiddleburyConesIsAboutStereoBMAccuracy) {
  const ConesResult r = RunCones(RectifiedOptions(1));
  EXPECT_GT(r.points, 100000u);
  EXPECT_LT(r.bad_fraction, 0.075);  // measured 6.8%; StereoBM 6.4% on the same pair
}

}  // namespace
}  // namespace rover
