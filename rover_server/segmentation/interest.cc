#include "rover_server/segmentation/interest.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rover {

double AcquireInterest(const SignatureHvd& candidate, const std::vector<SignatureHvd>& cached, double used_fraction,
                       const proto::InterestOptions& options) {
  double nearest = options.expected_difference();
  if (!cached.empty()) {
    nearest = std::numeric_limits<double>::infinity();
    for (const SignatureHvd& s : cached) {
      const double dh = candidate[0] - s[0], dv = candidate[1] - s[1], dd = candidate[2] - s[2];
      nearest = std::min(nearest, std::sqrt(dh * dh + dv * dv + dd * dd));
    }
  }
  const double v = std::isfinite(used_fraction) ? std::clamp(used_fraction, 0.0, 1.0) : 1.0;
  return nearest / options.expected_difference() * std::exp(-options.beta() * v);
}

bool WorthAcquiring(double interest, const proto::InterestOptions& options) {
  // A hair below the threshold still counts: the empty cache's 1.0 must pass a 1.0 threshold
  // whatever rounding the normalisation brought.
  return interest >= options.threshold() - 1e-9;
}

}  // namespace rover
