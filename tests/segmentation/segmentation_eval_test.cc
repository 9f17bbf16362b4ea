// The evaluation's grading in thesis table 4.2's categories, and a small run of it end to end.
#include "rover_server/lab/segmentation_eval.h"

#include <gtest/gtest.h>

#include "common/options/options_loader.h"
#include "rover_server/segmentation/segmentation_options.h"

namespace rover {
namespace {

constexpr double kCorrect = 0.02, kQuestionable = 0.05;

GradeResult Grade(const std::vector<GradedSample>& truth, const std::vector<GradedBlob>& blobs) {
  return GradeImage(truth, blobs, kCorrect, kQuestionable);
}

TEST(SegmentationGradeTest, NoSampleAndNoBlobIsCorrectNoSample) {
  EXPECT_EQ(Grade({}, {}).grade, SegmentationGrade::kCorrectNoSample);
  // A sample at the workspace's border (not required) and no blob: still correct.
  EXPECT_EQ(Grade({{7, false, 40}}, {}).grade, SegmentationGrade::kCorrectNoSample);
}

TEST(SegmentationGradeTest, FoundWithinTwoCentimetresIsCorrectSample) {
  const GradeResult r = Grade({{7, true, 40}}, {{1, {{7, 30}}, {0.012}}});
  EXPECT_EQ(r.grade, SegmentationGrade::kCorrectSample);
  ASSERT_EQ(r.errors_m.size(), 1u);
  EXPECT_DOUBLE_EQ(r.errors_m[0], 0.012);
}

TEST(SegmentationGradeTest, TwoToFiveCentimetresOffOrMergedIsQuestionable) {
  EXPECT_EQ(Grade({{7, true, 40}}, {{1, {{7, 30}}, {0.03}}}).grade, SegmentationGrade::kQuestionable);
  // One blob over two samples, a third or more of each: found, but merged.
  EXPECT_EQ(Grade({{7, true, 40}, {8, true, 30}}, {{1, {{7, 30}, {8, 20}}, {0.01, 0.04}}}).grade,
            SegmentationGrade::kQuestionable);
  // A few pixels of a neighbour in the blob's skirt are not a merge.
  EXPECT_EQ(Grade({{7, true, 40}, {8, false, 30}}, {{1, {{7, 30}, {8, 2}}, {0.01, 0.06}}}).grade,
            SegmentationGrade::kCorrectSample);
}

TEST(SegmentationGradeTest, ABlobOnNoSampleOrFarOffIsAFalsePositive) {
  EXPECT_EQ(Grade({}, {{1, {}, {}}}).grade, SegmentationGrade::kFalsePositive);
  // Even when the real sample was found too.
  EXPECT_EQ(Grade({{7, true, 40}}, {{1, {{7, 30}}, {0.01}}, {2, {}, {}}}).grade, SegmentationGrade::kFalsePositive);
  EXPECT_EQ(Grade({{7, true, 40}}, {{1, {{7, 30}}, {0.08}}}).grade, SegmentationGrade::kFalsePositive);
}

TEST(SegmentationGradeTest, ARequiredSampleNoBlobCoversIsAFalseNegative) {
  EXPECT_EQ(Grade({{7, true, 40}}, {}).grade, SegmentationGrade::kFalseNegative);
  EXPECT_EQ(Grade({{7, true, 40}, {8, true, 40}}, {{1, {{7, 30}}, {0.01}}}).grade, SegmentationGrade::kFalseNegative);
}

TEST(SegmentationEvalTest, ASmallRunCountsEveryImageOnceAndShardsAddUp) {
  auto rig = ReadStereoRigYaml(DefaultDeployDir() + "/calibration/sim_stereo_256x243.yml");
  ASSERT_TRUE(rig.ok());
  SegmentationEvalOptions eval;
  eval.images = 12;
  eval.images_per_world = 6;
  eval.seed = 3;
  auto whole = EvaluateSegmentationOnSim(*rig, DefaultSegmentationOptions(), eval);
  ASSERT_TRUE(whole.ok()) << whole.status().message();
  const SegmentationEvalResult& r = *whole;
  EXPECT_EQ(r.images, 12);
  EXPECT_EQ(r.correct_sample + r.correct_no_sample + r.questionable + r.false_positive + r.false_negative, 12);
  EXPECT_GE(r.images_with_sample, r.correct_sample);
  // Two shards grade the same images as the whole.
  int sum = 0, correct = 0;
  for (int k = 0; k < 2; ++k) {
    SegmentationEvalOptions shard = eval;
    shard.shard_index = k;
    shard.shard_count = 2;
    auto part = EvaluateSegmentationOnSim(*rig, DefaultSegmentationOptions(), shard);
    ASSERT_TRUE(part.ok());
    sum += part->images;
    correct += part->correct_sample + part->correct_no_sample;
  }
  EXPECT_EQ(sum, 12);
  EXPECT_EQ(correct, r.correct_sample + r.correct_no_sample);
}

}  // namespace
}  // namespace rover
