#pragma once

#include <array>
#include <vector>

#include "proto/segmentation.pb.h"

namespace rover {

// A sample's texture signature in (H, V, D), each channel in [0, 1] (thesis eq. 3.1).
using SignatureHvd = std::array<double, 3>;

// Eq. 3.27: the smallest Euclidean distance in (H, V, D) from `candidate` to the signatures of
// the samples already cached, divided by options.expected_difference(), times exp(-beta v) for
// the cache's used volume fraction v (clamped to [0, 1]). An empty cache has nothing to compare
// with: its distance counts as the expected difference, so the first sample scores exactly
// exp(0) = 1.0, at the thesis's threshold of 1.0; later samples must differ from every cached one
// by more than the norm, and more so as the cache fills (3.5.5: "more selective behavior").
double AcquireInterest(const SignatureHvd& candidate, const std::vector<SignatureHvd>& cached,
                       double used_fraction, const proto::InterestOptions& options);

// Whether a sample of this interest is worth acquiring: at or above the threshold.
bool WorthAcquiring(double interest, const proto::InterestOptions& options);

}  // namespace rover
