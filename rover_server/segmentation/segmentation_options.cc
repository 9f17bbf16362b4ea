#include "rover_server/segmentation/segmentation_options.h"

#include <cmath>
#include <string>

namespace rover {
namespace {

bool Positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

proto::SegmentationOptions DefaultSegmentationOptions() {
  proto::SegmentationOptions o;
  // The terrain maps' signature (thesis 3.1.2): two levels, threshold 4, windows 8 and 4.
  o.set_wavelet_levels(2);
  o.set_wavelet_threshold(4.0);
  o.set_level1_window(8);
  o.set_level2_window(4);
  o.set_step_px(2);  // thesis 3.5.1
  // MicroArm-I's "maximum manipulability" region between the wheels (fig. 3.18): ahead of the
  // front wheels (x 0.25 m) and the arm's base (0.30 m), inside the track (wheels at +-0.2 m),
  // within the scoop's comfortable reach.
  o.set_workspace_x_min_m(0.38);
  o.set_workspace_x_max_m(0.62);
  o.set_workspace_y_min_m(-0.16);
  o.set_workspace_y_max_m(0.16);
  // The terrain maps' ground patches, low in the image between the front wheels.
  for (double f : {0.30, 0.84, 0.46, 0.97, 0.54, 0.84, 0.70, 0.97}) o.add_adaptation_fractions(f);
  // The thesis gives no value; the terrain maps' 0.7 (L1 over the three channels) separates the
  // simulated yard's rock from its soil. Segmentation looks at closer, smaller stones, so it is
  // "overly cautious" by design (3.5.1): the edge test decides.
  o.set_texture_threshold(0.5);
  o.set_edge_window_px(20);  // thesis 3.5.2
  o.set_edge_binary_factor(2.0);
  o.set_edge_keep_factor(1.5);
  o.set_min_blob_points(4);
  // The scoop takes the yard's samples, 2-6 cm (thesis 2.1.2); a little slack either side for the
  // estimate's error.
  o.set_min_diameter_m(0.01);
  o.set_max_diameter_m(0.09);
  o.set_match_min_score(0.6);  // the pixel locator's: a centroid is one match, vouched for by the blob
  o.set_separate_by_edges_px(0);
  o.set_ground_median(false);
  o.set_centroid_from_edges(false);
  o.set_max_saturated_fraction(0.5);
  o.set_workspace_margin_m(0.10);
  return o;
}

Status ValidateSegmentationOptions(const proto::SegmentationOptions& o) {
  if (o.wavelet_levels() < 1 || o.wavelet_levels() > 2) return Status::Error("segmentation.wavelet_levels must be 1 or 2");
  if (!Positive(o.wavelet_threshold())) return Status::Error("segmentation.wavelet_threshold must be > 0");
  if (o.level1_window() < 1 || o.level2_window() < 1 || o.level1_window() > 64 || o.level2_window() > 64) {
    return Status::Error("segmentation.level1_window and level2_window must be in [1, 64]");
  }
  if (o.step_px() < 1 || o.step_px() > 16) return Status::Error("segmentation.step_px must be in [1, 16]");
  if (!(o.workspace_x_min_m() < o.workspace_x_max_m()) || !(o.workspace_y_min_m() < o.workspace_y_max_m()) ||
      !std::isfinite(o.workspace_x_min_m() + o.workspace_x_max_m() + o.workspace_y_min_m() + o.workspace_y_max_m())) {
    return Status::Error("segmentation.workspace_* must be finite with x_min < x_max and y_min < y_max");
  }
  if (o.adaptation_fractions_size() == 0 || o.adaptation_fractions_size() % 4 != 0) {
    return Status::Error("segmentation.adaptation_fractions needs groups of four fractions x0, y0, x1, y1");
  }
  for (int i = 0; i < o.adaptation_fractions_size(); i += 4) {
    for (int k = 0; k < 4; ++k) {
      const double f = o.adaptation_fractions(i + k);
      if (!(f >= 0.0 && f <= 1.0)) return Status::Error("segmentation.adaptation_fractions must lie in [0, 1]");
    }
    if (!(o.adaptation_fractions(i) < o.adaptation_fractions(i + 2)) ||
        !(o.adaptation_fractions(i + 1) < o.adaptation_fractions(i + 3))) {
      return Status::Error("segmentation.adaptation_fractions: each patch needs x0 < x1 and y0 < y1");
    }
  }
  if (!Positive(o.texture_threshold())) return Status::Error("segmentation.texture_threshold must be > 0");
  if (o.edge_window_px() < 2 || o.edge_window_px() > 100) return Status::Error("segmentation.edge_window_px must be in [2, 100]");
  if (!Positive(o.edge_binary_factor()) || !Positive(o.edge_keep_factor())) {
    return Status::Error("segmentation.edge_binary_factor and edge_keep_factor must be > 0");
  }
  if (o.min_blob_points() < 1) return Status::Error("segmentation.min_blob_points must be >= 1");
  if (!(o.min_diameter_m() >= 0.0) || !Positive(o.max_diameter_m()) || o.min_diameter_m() >= o.max_diameter_m()) {
    return Status::Error("segmentation: need 0 <= min_diameter_m < max_diameter_m");
  }
  if (!(o.match_min_score() > 0.0 && o.match_min_score() < 1.0)) {
    return Status::Error("segmentation.match_min_score must be in (0, 1)");
  }
  if (o.separate_by_edges_px() > 20) return Status::Error("segmentation.separate_by_edges_px must be in [0, 20]");
  if (!(o.max_saturated_fraction() > 0.0 && o.max_saturated_fraction() <= 1.0)) {
    return Status::Error("segmentation.max_saturated_fraction must be in (0, 1]");
  }
  if (!Positive(o.workspace_margin_m())) return Status::Error("segmentation.workspace_margin_m must be > 0");
  return Status::Ok();
}

proto::InterestOptions DefaultInterestOptions() {
  proto::InterestOptions o;
  // The thesis leaves beta tunable; 1 halves interest by about two thirds of a full cache.
  o.set_beta(1.0);
  // A typical H,D,V distance between two of the yard's samples' signatures (each channel in
  // [0, 1]); the thesis normalises "by some expected average texture difference between samples".
  o.set_expected_difference(0.15);
  o.set_threshold(1.0);  // thesis 3.5.5
  return o;
}

Status ValidateInterestOptions(const proto::InterestOptions& o) {
  if (!Positive(o.beta())) return Status::Error("interest.beta must be > 0");
  if (!Positive(o.expected_difference())) return Status::Error("interest.expected_difference must be > 0");
  if (!Positive(o.threshold())) return Status::Error("interest.threshold must be > 0");
  return Status::Ok();
}

}  // namespace rover
