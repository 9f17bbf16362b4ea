#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "common/status/status.h"
#include "proto/segmentation.pb.h"
#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/perception/haar_wavelet.h"
#include "rover_server/perception/texture_signature.h"
#include "rover_server/segmentation/interest.h"

namespace rover {

// Why a blob is not offered as a sample.
enum class BlobVerdict {
  kSample,      // collectable: located in 3-D, its estimated size within the scoop's range
  kNotLocated,  // no right-image match for its centroid, or the match lands outside the workspace
  kTooSmall,
  kTooLarge,    // a rock the arm cannot take
  kAtBorder,    // reaches in from outside the workspace (reject_border_blobs)
};
const char* BlobVerdictName(BlobVerdict verdict);

struct SegmentedBlob {
  int number = 0;                                    // 1-based label, as drawn on the overlays
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();  // left image, of the blob's pixels
  int area_px = 0;                                   // after gap filling
  int kept_points = 0;                               // correlated grid points in it
  cv::Rect box;                                      // bounding box, left image
  SignatureHvd signature{};                          // at the centroid
  BlobVerdict verdict = BlobVerdict::kNotLocated;
  std::string reason;                                // why it is not a sample, for people
  // The 3-D location (when the right image matched): pixel pair and points.
  bool located = false;
  Eigen::Vector2d right_px = Eigen::Vector2d::Zero();
  double match_score = 0.0;
  Eigen::Vector3d p_left_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_rover_m = Eigen::Vector3d::Zero();
  // Size, from the extent of the thresholded edges inside the blob (the sample's outline; the blob
  // itself is widened by the texture and edge windows) at the located range.
  double diameter_m = 0.0;
  double volume_m3 = 0.0;  // a flattened ellipsoid's solid, as the cache model counts it
};

// The stages as images the left image's size (CV_8UC1, 255 = set; labels CV_32SC1), for
// overlays and tests. Outside the workspace everything is 0.
struct SegmentationStages {
  cv::Mat texture_points;  // 3.5.1: grid points whose texture differs from the ground's
  cv::Mat raw_edges;       // 3.5.2: |dI/dx| + |dI/dy| (CV_16UC1), over the workspace and its windows
  cv::Mat binary_edges;    // ... thresholded at edge_binary_factor x the ground's edginess
  cv::Mat kept_points;     // 3.5.3: texture points whose edge window passes
  cv::Mat filled;          // 3.5.4: kept points with the one-pixel gaps filled
  cv::Mat labels;          // blob numbers
};

struct Segmentation {
  cv::Rect workspace;              // the search region in the left image
  SignatureHvd ground{};           // the adaptation area's signature
  double ground_edginess = 0.0;    // mean raw edge over the adaptation area
  int texture_points = 0;
  int kept_points = 0;
  std::vector<SegmentedBlob> blobs;  // every blob, samples and the rest, by number
  SegmentationStages stages;
  double time_ms = 0.0;

  int sample_count() const;
};

// Thesis 3.5.1-3.5.4 and 3.5.6 on one stereo pair from the calibrated navigation cameras: texture
// points over the workspace, edges, their correlation, gap filling and blobs, each blob's centroid
// found in the right image and triangulated. Holds its buffers between frames (one instance per
// thread).
class SampleSegmenter {
 public:
  // `geometry` must outlive the segmenter (its rig's camera mount places the workspace). Fails when
  // the options are invalid or the workspace is not in the left camera's view.
  static StatusOr<SampleSegmenter> Create(const proto::SegmentationOptions& options,
                                          const CalibratedGeometry* geometry);

  // Segments the pair into `out` (its buffers reused). Errors, never a phantom sample: images that
  // are not 8-bit grey of the calibration's size, a workspace black or saturated, a workspace
  // without any texture to adapt to.
  Status Segment(const cv::Mat& left, const cv::Mat& right, Segmentation* out);
  // The stages and blobs of the left image alone (no 3-D: every blob kNotLocated, size unknown).
  Status SegmentLeft(const cv::Mat& left, Segmentation* out);

  const cv::Rect& workspace() const { return workspace_; }
  const proto::SegmentationOptions& options() const { return options_; }

 private:
  SampleSegmenter(const proto::SegmentationOptions& options, const CalibratedGeometry* geometry, cv::Rect workspace);
  Status CheckImage(const cv::Mat& image, const char* which) const;
  // 3.5.4 on the kept points: gap filling, labels, each blob's centroid and signature.
  void LabelBlobs(Segmentation* out);
  void Locate(const cv::Mat& left, const cv::Mat& right, Segmentation* out) const;

  proto::SegmentationOptions options_;
  const CalibratedGeometry* geometry_;
  cv::Rect workspace_;
  std::vector<int> windows_;
  HaarPyramid pyramid_;
  HaarScratch scratch_;
  TextureField field_;
  cv::Mat edge_integral_;
};

}  // namespace rover
