// rover_lab eval roaming-acquisition's own parts: the cache's record against eq. 3.27, the rates
// over seeds, the JSON's keys, and a few steps closed-loop in a small yard whose truth is known.
#include <string>

#include <gtest/gtest.h>

#include "rover_server/behaviors/perception_service.h"
#include "rover_server/estimation/estimation_options.h"
#include "rover_server/lab/roaming_acquisition_eval.h"
#include "rover_server/planning/planning_options.h"
#include "rover_server/sim/sim_rover.h"
#include "common/options/options_loader.h"

namespace rover {
namespace {

proto::CachedSampleRecord Cached(std::uint32_t id, double h, double v, double d, double bulk_m3) {
  proto::CachedSampleRecord r;
  r.set_sample_id(id);
  r.set_h(h);
  r.set_v(v);
  r.set_d(d);
  r.set_bulk_volume_m3(bulk_m3);
  return r;
}

proto::InterestOptions Interest() {
  proto::InterestOptions o;
  o.set_threshold(1.0);
  o.set_expected_difference(0.2);
  o.set_beta(1.0);
  return o;
}

TEST(CacheCheckTest, ADepositCloserThanEq327AllowsAtItsFillIsAViolation) {
  proto::SampleCacheRecord record;
  record.set_volume_m3(1.0);
  // 2 at 0.3 from 1 into an empty-but-one cache (fill 0.0 before it: 0.2 allowed): fine. 3 at 0.25
  // from 2 when the cache is half full: eq. 3.27 asks for 0.2 * e^0.5 = 0.33.
  *record.add_samples() = Cached(1, 0.5, 0.5, 0.5, 0.0);
  *record.add_samples() = Cached(2, 0.8, 0.5, 0.5, 0.5);
  *record.add_samples() = Cached(3, 0.8, 0.75, 0.5, 0.1);
  const CacheCheck check = CheckCacheSignatures(record, Interest());
  EXPECT_EQ(check.samples, 3);
  EXPECT_EQ(check.violations, 1) << check.why;
  EXPECT_NE(check.why.find("sample 3 lies"), std::string::npos) << check.why;
  EXPECT_EQ(check.why.find("sample 2 lies"), std::string::npos) << "judged at its own fill (0%), not a later one";
  EXPECT_NEAR(check.min_distance, 0.25, 1e-9);
  EXPECT_NEAR(check.min_margin, 0.25 / (0.2 * std::exp(0.5)), 1e-9);
}

TEST(CacheCheckTest, SamplesFarEnoughApartPass) {
  proto::SampleCacheRecord record;
  record.set_volume_m3(1.0);
  *record.add_samples() = Cached(1, 0.1, 0.1, 0.1, 0.2);
  *record.add_samples() = Cached(2, 0.9, 0.1, 0.1, 0.2);
  *record.add_samples() = Cached(3, 0.1, 0.9, 0.1, 0.2);
  EXPECT_EQ(CheckCacheSignatures(record, Interest()).violations, 0);
  EXPECT_EQ(CheckCacheSignatures(proto::SampleCacheRecord{}, Interest()).samples, 0);
}

TEST(RoamingAcquisitionSummaryTest, RatesAddUpOverSeeds) {
  std::vector<RoamingAcquisitionRun> runs(2);
  runs[0].steps = 172;
  runs[0].attempts = 10;
  runs[0].successes = 9;
  runs[0].collisions = 1;
  runs[0].table_4_2.Count(SegmentationGrade::kCorrectSample);
  runs[0].table_4_2.Count(SegmentationGrade::kFalsePositive);
  runs[0].cache.violations = 1;
  runs[1].steps = 100;
  runs[1].attempts = 10;
  runs[1].successes = 10;
  runs[1].table_4_2.Count(SegmentationGrade::kCorrectNoSample);
  runs[1].table_4_2.Count(SegmentationGrade::kCorrectNoSample);
  const RoamingAcquisitionSummary s = SummarizeRoamingAcquisition(runs);
  EXPECT_EQ(s.runs, 2);
  EXPECT_EQ(s.steps, 272);
  EXPECT_EQ(s.collisions, 1);
  EXPECT_EQ(s.cache_violations, 1);
  EXPECT_DOUBLE_EQ(s.success_rate, 19.0 / 20.0);
  EXPECT_EQ(s.table_4_2.images, 4);
  EXPECT_DOUBLE_EQ(s.table_4_2.percent_correct(), 75.0);
  EXPECT_DOUBLE_EQ(s.table_4_2.percent_false_positive(), 25.0);
  const std::string json = RoamingAcquisitionJson(runs[0]);
  for (const char* key : {"\"steps\": 172", "\"collisions\": 1", "\"acquired\"", "\"attempts\": 10", "\"successes\": 9",
                          "\"cache_fill\"", "\"skipped_interesting\"", "\"table_4_2\": {\"images\": 2",
                          "\"false_positive\": 1", "\"cycle_ms_median\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
}

RoamingAcquisitionOptions SmallRun() {
  RoamingAcquisitionOptions o;
  o.base.deploy_dir = DefaultDeployDir();
  o.base.config = SimRover::DefaultConfig();
  *o.base.config.mutable_perception() = DefaultPerceptionOptions();
  *o.base.config.mutable_estimation() = DefaultEstimationOptions();
  *o.base.config.mutable_planning() = DefaultPlanningOptions();
  o.steps = 3;
  o.grading.near_m = o.base.config.perception().near_m();
  return o;
}

// A 4 x 4 m yard, plain soil, the rover at (1, 2) facing +x; `sample_ahead_m` > 0 puts one 4 cm
// sample that far straight ahead (the workspace spans 0.38-0.62 m ahead, +-0.16 m aside).
proto::World SmallYard(double sample_ahead_m) {
  proto::World w;
  w.set_name("small");
  w.set_size_x_m(4.0);
  w.set_size_y_m(4.0);
  w.set_base_softness(0.3);
  w.mutable_sun()->set_azimuth_deg(135);
  w.mutable_sun()->set_elevation_deg(50);
  w.set_start_x_m(1.0);
  w.set_start_y_m(2.0);
  w.set_start_yaw_deg(0.0);
  if (sample_ahead_m > 0.0) {
    proto::Rock* r = w.add_rocks();
    r->set_x_m(1.0 + sample_ahead_m);
    r->set_y_m(2.0);
    r->set_radius_x_m(0.02);
    r->set_radius_y_m(0.018);
    r->set_radius_z_m(0.014);
    r->set_embed_m(0.003);
    r->set_sample(true);
    r->set_albedo(0.75);
  }
  return w;
}

TEST(RoamingAcquisitionEvalTest, EveryLookIsGradedAgainstTheTruthAtItsCapture) {
  const RoamingAcquisitionOptions options = SmallRun();
  auto run = RunRoamingAcquisition(SmallYard(0.5), options, 7);
  ASSERT_TRUE(run.ok()) << run.status().message();
  EXPECT_EQ(run->steps, 3) << run->end << ": " << run->end_message;
  EXPECT_EQ(run->faults, 0);
  EXPECT_EQ(run->step_log.size(), 3u);
  const SegmentationEvalResult& t = run->table_4_2;
  ASSERT_EQ(t.images, 3) << "one graded image a cycle";
  EXPECT_EQ(t.correct_sample + t.correct_no_sample + t.questionable + t.false_positive + t.false_negative, 3);
  ASSERT_EQ(t.per_image.size(), 3u);
  // The first look, from the start: the sample lies in the workspace and is found where it is.
  EXPECT_EQ(t.per_image[0].samples_in_workspace, 1);
  EXPECT_EQ(t.per_image[0].grade, SegmentationGrade::kCorrectSample) << t.per_image[0].why;
  EXPECT_GE(t.images_with_sample, 1);
  EXPECT_GT(run->cycle_ms_median, 0.0);
  // The executive takes it at once (an empty cache rates any sample 1.0, the threshold); the yard
  // has no other sample, so no image may offer one.
  EXPECT_EQ(run->attempts, 1);
  EXPECT_EQ(run->successes, 1);
  EXPECT_EQ(run->acquired, 1);
  EXPECT_EQ(run->acquired_true, 1) << "the rock really is in the simulated cache";
  EXPECT_EQ(run->cache.samples, 1);
  EXPECT_GT(run->cache_fill, 0.0);
  ASSERT_EQ(run->attempt_log.size(), 1u);
  EXPECT_NEAR(run->attempt_log[0].target_true_xy.x(), 1.5, 0.05);
  EXPECT_NEAR(run->attempt_log[0].target_true_xy.y(), 2.0, 0.05);
  EXPECT_EQ(t.false_positive, 0);
}

TEST(RoamingAcquisitionEvalTest, AnEmptyYardGivesOnlyCorrectNoSampleAndNoCollision) {
  auto run = RunRoamingAcquisition(SmallYard(0.0), SmallRun(), 7);
  ASSERT_TRUE(run.ok()) << run.status().message();
  EXPECT_EQ(run->table_4_2.images, 3);
  EXPECT_EQ(run->table_4_2.images_with_sample, 0);
  EXPECT_EQ(run->table_4_2.correct_no_sample, 3);
  EXPECT_EQ(run->collisions, 0);
  EXPECT_EQ(run->attempts, 0);
  EXPECT_EQ(run->acquired, 0);
  EXPECT_GT(run->distance_m, 0.0) << "the rover roamed";
}

}  // namespace
}  // namespace rover
