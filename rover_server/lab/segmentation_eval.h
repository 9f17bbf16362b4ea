#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/camera/stereo_rig.h"
#include "common/status/status.h"
#include "proto/segmentation.pb.h"

namespace rover {

class SimWorld;
struct Segmentation;
struct StereoRender;

// Thesis table 4.2's categories, graded against the simulator's truth.
enum class SegmentationGrade { kCorrectSample, kCorrectNoSample, kQuestionable, kFalsePositive, kFalseNegative };
const char* SegmentationGradeName(SegmentationGrade grade);

struct SegmentationEvalOptions {
  int images = 172;  // thesis 4.6: 172 pairs
  std::uint64_t seed = 1;
  // Grade only images i with i % shard_count == shard_index (0-based): the same images, scenes and
  // noise as in the whole run, so shards' counts add up to the whole run's.
  int shard_index = 0;
  int shard_count = 1;
  std::string out_dir;  // when set: overlays of every misclassified image
  // A sample counts as in the workspace when its centre lies inside it; within this of its border
  // (either side) it may be found or not, and a blob on it is no false positive.
  double border_m = 0.02;
  double correct_error_m = 0.02;       // centroid within this: correct
  double questionable_error_m = 0.05;  // ... within this: questionable; beyond, a blob where no sample is
  int images_per_world = 50;           // a new random yard every so many images
  // The nearest depth the pixel locator searches along a ray: the rover's PerceptionOptions.near_m
  // (rover_lab passes DefaultPerceptionOptions()'s).
  double near_m = 0.15;
};

// One image's truth and offered blobs, as the grading sees them.
struct GradedSample {
  std::uint32_t id = 0;
  bool required = false;  // a collectable sample whose centre is inside the workspace
  int pixels = 0;         // seen in the left image
};
struct GradedBlob {
  int number = 0;
  std::vector<std::pair<std::uint32_t, int>> covered;  // sample id, the blob's pixels on it
  std::vector<double> error_m;                         // the blob's 3-D error to each covered sample
};
struct GradeResult {
  SegmentationGrade grade = SegmentationGrade::kCorrectNoSample;
  std::vector<double> errors_m;  // the best error of each required sample found
  std::string why;
};
// Table 4.2's categories: a blob on no sample, or located further than questionable_error_m from
// the sample it covers, is a false positive; else a required sample no blob covers is a false
// negative; else a blob covering two samples substantially (a third of either's pixels) or a
// sample found beyond correct_error_m is questionable; else correct (sample or no sample).
GradeResult GradeImage(const std::vector<GradedSample>& truth, const std::vector<GradedBlob>& blobs,
                       double correct_error_m, double questionable_error_m);

// One sample rock seen in a rendered left image.
struct ViewTruthSample {
  std::uint32_t id = 0;
  bool required = false;  // centre inside the workspace (not within border_m of its edge), >= 6 pixels seen
  int pixels = 0;         // seen in the left image
  Eigen::Vector3d centroid_left_m = Eigen::Vector3d::Zero();  // mean of its seen surface points, true left camera
};
struct GradedView {
  GradeResult graded;
  int samples_in_workspace = 0;  // truth: required samples
  int samples_found = 0;         // blobs the segmenter offered as samples
  std::map<std::uint32_t, ViewTruthSample> truth;
};
// Grades a segmentation of `render`'s left image against the renderer's truth behind it (the rock
// ids and surface points of each pixel, the rover's true pose at the capture), in table 4.2's
// categories (GradeImage) with `eval`'s border_m, correct_error_m and questionable_error_m. The
// blobs' 3-D points (rover frame, through the calibration) are compared with the true centroids
// carried into the rover frame through the true camera mount. `world` must be the one rendered,
// as it was at the capture (before a sample was picked up).
GradedView GradeSegmentedView(const SimWorld& world, const StereoRender& render, const Segmentation& seg,
                              const proto::SegmentationOptions& options, const SegmentationEvalOptions& eval);
// The left image with the truth's outlines (required samples bright), the kept and texture points,
// and the blobs (samples red, the rest magenta), doubled in size.
void WriteGradedOverlay(const StereoRender& render, const Segmentation& seg, const GradedView& view,
                        const std::string& path);

struct SegmentationEvalImage {
  int index = 0;
  SegmentationGrade grade = SegmentationGrade::kCorrectNoSample;
  int samples_in_workspace = 0;  // truth
  int samples_found = 0;         // blobs the segmenter offered as samples
  double time_ms = 0.0;
  std::string why;               // for the misclassified: what went wrong
};

struct SegmentationEvalResult {
  int images = 0;
  int correct_sample = 0, correct_no_sample = 0, questionable = 0, false_positive = 0, false_negative = 0;
  int images_with_sample = 0;           // truth: at least one collectable sample in the workspace
  std::vector<double> centroid_errors_m;  // every found sample's 3-D centroid error
  double centroid_error_median_m = 0.0;   // NaN when no sample was found
  double median_time_ms = 0.0;
  std::vector<SegmentationEvalImage> per_image;
  double percent_correct() const { return images ? 100.0 * (correct_sample + correct_no_sample) / images : 0.0; }
  double percent_false_positive() const { return images ? 100.0 * false_positive / images : 0.0; }
  void Count(SegmentationGrade grade);  // one more image in its category
};
// The figures as the --json of `rover_lab eval segmentation` prints them (one object, no newline).
std::string SegmentationResultJson(const SegmentationEvalResult& r);

// Renders `images` stereo pairs of random yards seen from the rover as it roams (sample-field
// density, closely spaced clusters as in fig. 3.25, large rocks, pits and low sun for shadows and
// edges), segments each through `calibration` (what the rover believes) and grades it against the
// renderer's truth.
StatusOr<SegmentationEvalResult> EvaluateSegmentationOnSim(const StereoRig& calibration,
                                                           const proto::SegmentationOptions& options,
                                                           const SegmentationEvalOptions& eval);

}  // namespace rover
