// rover_lab eval stereo's grading on rendered pairs (as `rover_lab eval stereo --poses 20
// --measured-band [--options deploy/presets/stereo_sim.textproto]`, seed 1): the numbers the
// thesis's pipeline must hold, and the sim preset's measured gain over it.
//
// Two kinds of bound. A requirement comes from the simulated targets (at most 0.3 points a map
// over 10 cm off inside 1.5 m and at least 93.5% of the seen rock covered, over 1,000 maps) or
// from a test's name (centimetre accuracy at half a metre), and is marked so. Every other bound
// is a regression pin: this implementation's own measurement (quoted beside it) plus a margin,
// there to catch a change that loses ground, not a figure anyone asked for; a deliberate change
// that moves the measurement moves the pin with it.
#include "rover_server/lab/stereo_eval.h"

#include <cstdio>
#include <optional>

#include <gtest/gtest.h>

#include "common/camera/stereo_rig.h"
#include "common/options/options_loader.h"
#include "rover_server/behaviors/perception_service.h"

namespace rover {
namespace {

struct Bench {
  SimWorld world;
  std::unique_ptr<StereoRenderer> renderer;
  StereoRig rig;
};

const Bench& TheBench() {
  static const Bench bench = [] {
    auto world = SimWorld::LoadFile(DefaultDeployDir() + "/worlds/roaming_yard.textproto");
    EXPECT_TRUE(world.ok()) << world.status().message();
    auto renderer = StereoRenderer::Create(*world, DefaultSimStereoOptions());
    EXPECT_TRUE(renderer.ok());
    auto rig = ReadStereoRigYaml(DefaultDeployDir() + "/calibration/sim_stereo_256x243.yml");
    EXPECT_TRUE(rig.ok());
    return Bench{std::move(world).value(), std::move(renderer).value(), *rig};
  }();
  return bench;
}

StereoEvalResult Evaluate(const std::string& preset, const std::vector<Pose2>& given_poses = {},
                          bool ground_mean = false, std::optional<PeerStereo> peer = std::nullopt,
                          int only_map = -1, bool ground_uncapped = false) {
  proto::PerceptionOptions options = DefaultPerceptionOptions();
  options.set_measured_epipolar_band(true);
  if (!preset.empty()) {
    const Status s = MergeTextProtoFile(DefaultDeployDir() + "/presets/" + preset, options.mutable_terrain_map());
    EXPECT_TRUE(s.ok()) << s.message();
  }
  if (ground_mean) options.mutable_terrain_map()->set_ground_median(false);
  if (ground_uncapped) options.mutable_terrain_map()->set_ground_max_texture(0.0);
  StereoEvalOptions eval;
  eval.poses = 20;
  eval.given_poses = given_poses;
  eval.peer = peer;
  eval.only_map = only_map;
  const Bench& b = TheBench();
  auto result = EvaluateStereoOnSim(b.world, *b.renderer, b.rig, options, eval);
  EXPECT_TRUE(result.ok()) << result.status().message();
  const StereoEvalResult r = result.ok() ? *result : StereoEvalResult{};
  std::printf("%s: %zu points, median %.1f mm at 0.5 m, %zu of %zu over 10 cm inside 1.5 m, rock coverage %.1f%% "
              "(mesh %.1f%%), plain soil %.1f%%\n",
              preset.empty() ? "thesis defaults" : preset.c_str(), r.points, 1000 * r.median_error_at_half_m,
              r.bad_in_lookahead, r.points_in_lookahead, 100 * r.rock_coverage, 100 * r.rock_mesh_coverage,
              100 * r.soil_fraction);
  return r;
}

TEST(StereoEvalTest, ThesisPipelineIsCentimetreAccurateAtHalfAMetreAndSparesThePlain) {
  const StereoEvalResult r = Evaluate("");
  EXPECT_EQ(r.maps, 20);
  ASSERT_GT(r.points, 100u);
  EXPECT_GT(r.median_error_at_half_m, 0.0);
  EXPECT_LE(r.median_error_at_half_m, 0.01);  // the name's claim: centimetre accuracy at 0.5 m; measured 9.2 mm
  EXPECT_LT(r.soil_fraction, 0.05);           // pin: measured 2.4%
  // The mesh covers at least what its points do, and the reasons for what it leaves account for
  // the rest.
  EXPECT_GE(r.rock_mesh_coverage, r.rock_coverage);
  EXPECT_GT(r.rock_coverage, 0.3);  // pin
  EXPECT_NEAR(r.rock_mesh_coverage + r.uncovered_unseen + r.uncovered_outside_area + r.uncovered_unmatched +
                  r.uncovered_not_interesting, 1.0, 1e-9);
  EXPECT_GT(r.uncovered_outside_area, 0.0);  // the thesis searches only the ground ahead
  EXPECT_GE(r.rock_mesh_coverage_seen, r.rock_mesh_coverage);
  // Pins: a rock's outline pixel and the one inside it are a fifth of the seen rock (measured
  // 20.4%), and the thesis's map misses more of its interior than a window's misplacement
  // explains (measured 83.7% covered).
  EXPECT_GT(r.seen_interior_fraction, 0.6);
  EXPECT_LT(r.seen_interior_fraction, 0.95);
  EXPECT_LT(r.rock_mesh_coverage_seen_interior, 0.9);
  // Pins: some bad points are outlines placed a pixel beside themselves, not all; the mesh covers
  // pixels and claims a wrong surface over a few of them (measured 29 of 115; 523 of 16,899).
  EXPECT_GT(r.bad_at_outline_in_lookahead, 0u);
  EXPECT_LT(r.bad_at_outline_in_lookahead, r.bad_in_lookahead);
  EXPECT_GT(r.mesh_pixels_in_lookahead, 1000u);
  EXPECT_GT(r.mesh_pixels_off_in_lookahead, 0u);
  EXPECT_LT(r.mesh_pixels_off_in_lookahead, r.mesh_pixels_in_lookahead / 10);
}

TEST(StereoEvalTest, PerMapRowsAddUpToTheTotalsAndNameTheirPoses) {
  // Two given poses, so the rows' poses can be checked against what was asked for.
  const std::vector<Pose2> poses = {{1.31, 1.31, DegToRad(45.0)}, {4.44, 2.53, DegToRad(-30.2)}};
  const StereoEvalResult r = Evaluate("stereo_sim.textproto", poses);
  ASSERT_EQ(r.per_map.size(), poses.size());
  std::size_t points = 0, in_lookahead = 0, bad = 0, maps_with_bad = 0, rock = 0, covered = 0, unseen = 0, rest = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const StereoEvalMap& m = r.per_map[i];
    EXPECT_DOUBLE_EQ(m.pose.x_m, poses[i].x_m);
    EXPECT_DOUBLE_EQ(m.pose.yaw_rad, poses[i].yaw_rad);
    EXPECT_GT(m.rock_pixels, 0u);
    // Every rock pixel is covered or uncovered for one reason.
    EXPECT_EQ(m.rock_mesh_covered + m.unseen + m.outside_area + m.unmatched + m.not_interesting, m.rock_pixels);
    EXPECT_GT(m.time_ms, 0.0);
    points += m.points;
    in_lookahead += m.points_in_lookahead;
    bad += m.bad_in_lookahead;
    maps_with_bad += m.bad_in_lookahead > 0;
    rock += m.rock_pixels;
    covered += m.rock_mesh_covered;
    unseen += m.unseen;
    rest += m.unmatched + m.not_interesting + m.outside_area;
  }
  EXPECT_EQ(points, r.points);
  EXPECT_EQ(in_lookahead, r.points_in_lookahead);
  EXPECT_EQ(bad, r.bad_in_lookahead);
  EXPECT_EQ(maps_with_bad, r.maps_with_bad);
  EXPECT_NEAR(static_cast<double>(covered) / rock, r.rock_mesh_coverage, 1e-9);
  EXPECT_NEAR(static_cast<double>(unseen) / rock, r.uncovered_unseen, 1e-9);
  // Pin: the second view has a near rock mostly outside the right image (measured 2,730 of its
  // 5,538 rock pixels inside 1.5 m unseen by both cameras).
  EXPECT_GT(3 * r.per_map[1].unseen, r.per_map[1].rock_pixels);
  EXPECT_GT(rest, 0u);
}

TEST(StereoEvalTest, SimPresetHasFarFewerBadPointsAndCoversMoreRockThanTheThesis) {
  const StereoEvalResult thesis = Evaluate("");
  const StereoEvalResult sim = Evaluate("stereo_sim.textproto");
  // Pins on the preset's gain: measured 1 vs 115 bad points of 1,375 and 1,013 inside 1.5 m,
  // 91.6% vs 74.9% of the rock inside 1.5 m covered (95.8% vs 79.3% of what both cameras see),
  // mesh pixels more than 10 cm off 49 of 19,018 vs 523 of 16,899. (Twenty maps; the rates are
  // judged on 1,000 below.)
  EXPECT_LT(3 * sim.bad_in_lookahead, thesis.bad_in_lookahead);
  EXPECT_LT(3 * sim.mesh_pixels_off_in_lookahead * thesis.mesh_pixels_in_lookahead,
            thesis.mesh_pixels_off_in_lookahead * sim.mesh_pixels_in_lookahead);
  EXPECT_GT(sim.points_in_lookahead, thesis.points_in_lookahead);
  EXPECT_LE(sim.median_error_at_half_m, thesis.median_error_at_half_m);
  EXPECT_LT(sim.soil_fraction, thesis.soil_fraction);
  EXPECT_GT(sim.rock_mesh_coverage, thesis.rock_mesh_coverage + 0.1);
  EXPECT_GT(sim.rock_mesh_coverage_seen, 0.9);
  // What the preset misses of the seen rock is mostly the two-pixel strip along outlines: inside
  // it, measured 99.0% covered (95.8% with the strip). Pin.
  EXPECT_GT(sim.rock_mesh_coverage_seen_interior, 0.97);
  EXPECT_GT(sim.rock_mesh_coverage_seen_interior, sim.rock_mesh_coverage_seen);
}

TEST(StereoEvalTest, SimPresetHoldsItsRatesOnAThousandMaps) {
  // Twenty maps hold a handful of bad points, too few to see a change of a fifth in their rate;
  // 200 poses of each of seeds 1-5 hold about 270: measured 271 (0.271 a map), in 189 maps, at
  // 94.01% of the seen rock covered and 2.33% of the points on plain soil (`rover_lab eval stereo
  // --poses 200 --measured-band --seed S --options deploy/presets/stereo_sim.textproto --json`,
  // S = 1..5; docs/terrain_maps.md).
  proto::PerceptionOptions options = DefaultPerceptionOptions();
  options.set_measured_epipolar_band(true);
  ASSERT_TRUE(
      MergeTextProtoFile(DefaultDeployDir() + "/presets/stereo_sim.textproto", options.mutable_terrain_map()).ok());
  const Bench& b = TheBench();
  std::size_t maps = 0, bad = 0, maps_with_bad = 0, seen = 0, covered = 0, points = 0;
  double soil_points = 0.0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    StereoEvalOptions eval;
    eval.poses = 200;
    eval.seed = seed;
    auto r = EvaluateStereoOnSim(b.world, *b.renderer, b.rig, options, eval);
    ASSERT_TRUE(r.ok()) << r.status().message();
    maps += static_cast<std::size_t>(r->maps);
    bad += r->bad_in_lookahead;
    maps_with_bad += r->maps_with_bad;
    points += r->points;
    soil_points += r->soil_fraction * static_cast<double>(r->points);
    for (const StereoEvalMap& m : r->per_map) {
      seen += m.rock_pixels - m.unseen;
      covered += m.rock_mesh_covered;
    }
  }
  ASSERT_EQ(maps, 1000u);
  ASSERT_GT(seen, 0u);
  std::printf("1,000 maps: %zu bad (%.3f a map) in %zu maps, seen rock covered %.2f%%, plain soil %.2f%%\n", bad,
              static_cast<double>(bad) / maps, maps_with_bad, 100.0 * covered / seen, 100.0 * soil_points / points);
  // The simulated targets (requirements): at most 0.3 bad points a map, at least 93.5% of the
  // seen rock covered.
  EXPECT_LE(10 * bad, 3 * maps);
  EXPECT_GE(static_cast<double>(covered) / seen, 0.935);
  // Regression pins: the measurement plus about twice its Poisson spread.
  EXPECT_LE(bad, 300u);            // measured 271 (here the pin and the requirement coincide)
  EXPECT_LE(maps_with_bad, 210u);  // measured 189
  EXPECT_LE(soil_points / points, 0.026);  // measured 2.33%
}

TEST(StereoEvalTest, TheGroundCapKeepsTheSoilQuietComingUpToARock) {
  // Poses coming up to a rock put it in the ground patches between the wheels; the median ground
  // then takes the rock's texture for the soil's, and the soil around it turns interesting. The
  // preset's ground_max_texture leaves the rock's samples out. Pins, measured on 100 such maps of
  // seed 1: 0.9% of the points on plain soil, 202 over 10 cm inside 1.5 m and 58.2% of the seen
  // rock covered, against 54.7%, 488 and 38.3% without the cap.
  proto::PerceptionOptions options = DefaultPerceptionOptions();
  options.set_measured_epipolar_band(true);
  ASSERT_TRUE(
      MergeTextProtoFile(DefaultDeployDir() + "/presets/stereo_sim.textproto", options.mutable_terrain_map()).ok());
  ASSERT_GT(options.terrain_map().ground_max_texture(), 0.0);
  proto::PerceptionOptions uncapped = options;
  uncapped.mutable_terrain_map()->set_ground_max_texture(0.0);
  StereoEvalOptions eval;
  eval.poses = 100;
  eval.approach = true;
  const Bench& b = TheBench();
  auto capped = EvaluateStereoOnSim(b.world, *b.renderer, b.rig, options, eval);
  auto plain = EvaluateStereoOnSim(b.world, *b.renderer, b.rig, uncapped, eval);
  ASSERT_TRUE(capped.ok() && plain.ok());
  EXPECT_LT(capped->soil_fraction, 0.05);
  EXPECT_GT(plain->soil_fraction, 0.3);
  EXPECT_LT(2 * capped->bad_in_lookahead, plain->bad_in_lookahead + plain->bad_in_lookahead / 5);
  EXPECT_GT(capped->rock_mesh_coverage_seen, plain->rock_mesh_coverage_seen + 0.1);
}

TEST(StereoEvalTest, AMapOfTheDrawGradedAloneIsItsRowOfTheWholeDraw) {
  // What --map is for: a map that --per-map singles out, graded again on its own with the same
  // pose and the same sensor noise, gives exactly its row (a given --pose renders other noise).
  const StereoEvalResult all = Evaluate("stereo_sim.textproto");
  ASSERT_EQ(all.per_map.size(), 20u);
  for (const int k : {0, 6, 19}) {
    const StereoEvalResult one = Evaluate("stereo_sim.textproto", {}, false, std::nullopt, k);
    ASSERT_EQ(one.per_map.size(), 1u) << "map " << k;
    const StereoEvalMap& alone = one.per_map[0];
    const StereoEvalMap& row = all.per_map[static_cast<std::size_t>(k)];
    EXPECT_EQ(row.index, k);
    EXPECT_EQ(alone.index, k);
    EXPECT_EQ(alone.pose.x_m, row.pose.x_m) << "map " << k;
    EXPECT_EQ(alone.pose.yaw_rad, row.pose.yaw_rad) << "map " << k;
    EXPECT_EQ(alone.map_points, row.map_points) << "map " << k;
    EXPECT_EQ(alone.points_in_lookahead, row.points_in_lookahead) << "map " << k;
    EXPECT_EQ(alone.bad_in_lookahead, row.bad_in_lookahead) << "map " << k;
    EXPECT_EQ(alone.rock_pixels, row.rock_pixels) << "map " << k;
    EXPECT_EQ(alone.rock_mesh_covered, row.rock_mesh_covered) << "map " << k;
    EXPECT_EQ(one.points, row.points) << "map " << k;
  }
  // The same pose given by value is the same view with other sensor noise, and another map
  // (measured on map 6: 414 points, 0 of 405 inside 1.5 m over 10 cm, against 400 and 0 of 398).
  const StereoEvalResult given = Evaluate("stereo_sim.textproto", {all.per_map[6].pose});
  ASSERT_EQ(given.per_map.size(), 1u);
  EXPECT_EQ(given.per_map[0].rock_pixels, all.per_map[6].rock_pixels);
  EXPECT_NE(given.per_map[0].map_points, all.per_map[6].map_points);
  // Out of the draw, or with given poses too: an error, not a silent empty result.
  proto::PerceptionOptions options = DefaultPerceptionOptions();
  StereoEvalOptions beyond;
  beyond.poses = 20;
  beyond.only_map = 20;
  const Bench& b = TheBench();
  auto r = EvaluateStereoOnSim(b.world, *b.renderer, b.rig, options, beyond);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("not among the 20 poses"), std::string::npos) << r.status().message();
  StereoEvalOptions both = beyond;
  both.only_map = 1;
  both.given_poses = {all.per_map[6].pose};
  EXPECT_FALSE(EvaluateStereoOnSim(b.world, *b.renderer, b.rig, options, both).ok());
}

TEST(StereoEvalTest, TheMedianGroundKeepsTheSoilQuietWithARockBetweenTheWheels) {
  // The console test's view after its drive: a rock right ahead lies in the ground patches, so
  // their mean signature looks textured and the soil everywhere turns interesting. Without the
  // ground cap, measured on the soil: 84% of the points with the mean, 41% with the median; over
  // 10 cm inside 1.5 m 12 and 6. With the preset's cap, 0% and 0 with either. Pins.
  const std::vector<Pose2> approach = {{1.31, 1.31, DegToRad(45.0)}};
  const StereoEvalResult mean = Evaluate("stereo_sim.textproto", approach, true, std::nullopt, -1, true);
  const StereoEvalResult median = Evaluate("stereo_sim.textproto", approach, false, std::nullopt, -1, true);
  const StereoEvalResult capped = Evaluate("stereo_sim.textproto", approach);
  EXPECT_EQ(median.maps, 1);
  EXPECT_GT(mean.soil_fraction, 0.7);
  EXPECT_LT(median.soil_fraction, 0.5);
  EXPECT_LT(median.bad_in_lookahead, mean.bad_in_lookahead);
  EXPECT_LT(capped.soil_fraction, 0.05);
  EXPECT_LE(capped.bad_in_lookahead, median.bad_in_lookahead);
}

TEST(StereoEvalTest, OpenCvBlockMatchingOnTheSameRendersIsGradedThroughTheCalibration) {
  // StereoBM on the pairs rectified through the believed calibration: centimetre-accurate at half
  // a metre (measured 6.0 mm), so the rectification and the way back to the original pixels are
  // right, and yet a fifth of its points inside 1.5 m are over 10 cm off (measured 18.9%, the
  // preset 0.07%): the bad-point target is strict for a dense matcher too. Pins.
  const StereoEvalResult bm = Evaluate("", {}, false, PeerStereo::kBlockMatching);
  const StereoEvalResult sim = Evaluate("stereo_sim.textproto");
  EXPECT_EQ(bm.maps, 20);
  EXPECT_GT(bm.points, 100000u);
  EXPECT_LT(bm.median_error_at_half_m, 0.01);
  ASSERT_GT(bm.points_in_lookahead, 0u);
  ASSERT_GT(sim.points_in_lookahead, 0u);
  const double bm_share = static_cast<double>(bm.bad_in_lookahead) / bm.points_in_lookahead;
  const double sim_share = static_cast<double>(sim.bad_in_lookahead) / sim.points_in_lookahead;
  EXPECT_GT(bm_share, 0.05);
  EXPECT_LT(10 * sim_share, bm_share);
  EXPECT_GT(bm.soil_fraction, 0.5);  // dense: the plain soil is mapped too
}

TEST(StereoEvalTest, PeerRejectsUnknownNamesAndPairsOfTheWrongSize) {
  EXPECT_FALSE(ParsePeerStereo("census").ok());
  ASSERT_TRUE(ParsePeerStereo("sgbm").ok());
  auto peer = OpenCvPeerMapper::Create(TheBench().rig, PeerStereo::kSemiGlobal);
  ASSERT_TRUE(peer.ok()) << peer.status().message();
  TerrainMap map;
  const cv::Mat small(100, 100, CV_8UC1, cv::Scalar(90));
  const Status s = peer->Compute(small, small, &map);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("calibration's size"), std::string::npos) << s.message();
  // A flat pair at the right size maps nothing rather than failing.
  const cv::Mat flat(TheBench().rig.left.height(), TheBench().rig.left.width(), CV_8UC1, cv::Scalar(90));
  ASSERT_TRUE(peer->Compute(flat, flat, &map).ok());
  EXPECT_TRUE(map.points.empty());
}

}  // namespace
}  // namespace rover
