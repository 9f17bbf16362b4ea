#pragma once

#include "common/status/status.h"
#include "proto/segmentation.pb.h"

namespace rover {

// The thesis's values where it gives them (3.5: a 2-pixel step, 20x20 edge windows, the terrain
// maps' wavelet and windows), and this project's measured choices where it does not (each
// justified in segmentation_options.cc).
proto::SegmentationOptions DefaultSegmentationOptions();
Status ValidateSegmentationOptions(const proto::SegmentationOptions& options);

// Eq. 3.27's normalisation and threshold (thesis: 1.0; beta is the thesis's tunable fall-off).
proto::InterestOptions DefaultInterestOptions();
Status ValidateInterestOptions(const proto::InterestOptions& options);

}  // namespace rover
