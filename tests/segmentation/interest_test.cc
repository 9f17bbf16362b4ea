// Eq. 3.27's interest: its normalisation (an empty cache scores 1.0 at the thesis's threshold of
// 1.0), the nearest cached sample deciding, and the fall-off with the cache's used volume.
#include "rover_server/segmentation/interest.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "rover_server/segmentation/segmentation_options.h"

namespace rover {
namespace {

TEST(InterestTest, EmptyCacheScoresOneAndPassesTheThesisThreshold) {
  const proto::InterestOptions o = DefaultInterestOptions();
  const double interest = AcquireInterest({0.3, 0.2, 0.1}, {}, 0.0, o);
  EXPECT_NEAR(interest, 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(o.threshold(), 1.0);
  EXPECT_TRUE(WorthAcquiring(interest, o));
}

TEST(InterestTest, DistanceIsNormalisedByTheExpectedDifferenceToTheNearestCachedSample) {
  proto::InterestOptions o = DefaultInterestOptions();
  o.set_expected_difference(0.2);
  // Nearest cached sample 0.1 away in H (3-4-5 to the other: 0.5 away): half the norm.
  const double interest = AcquireInterest({0.5, 0.5, 0.5}, {{0.6, 0.5, 0.5}, {0.8, 0.9, 0.5}}, 0.0, o);
  EXPECT_NEAR(interest, 0.5, 1e-12);
  EXPECT_FALSE(WorthAcquiring(interest, o));
  // A sample just like one already cached is of no interest at all.
  EXPECT_NEAR(AcquireInterest({0.6, 0.5, 0.5}, {{0.6, 0.5, 0.5}}, 0.0, o), 0.0, 1e-12);
  // Twice the norm from everything cached: worth it.
  EXPECT_NEAR(AcquireInterest({0.2, 0.5, 0.5}, {{0.6, 0.5, 0.5}}, 0.0, o), 2.0, 1e-12);
}

TEST(InterestTest, FallsOffWithTheUsedVolumeAsExpMinusBetaV) {
  proto::InterestOptions o = DefaultInterestOptions();
  o.set_beta(2.0);
  const SignatureHvd s{0.3, 0.3, 0.3};
  EXPECT_NEAR(AcquireInterest(s, {}, 0.5, o), std::exp(-1.0), 1e-12);
  EXPECT_NEAR(AcquireInterest(s, {}, 1.0, o), std::exp(-2.0), 1e-12);
  // An impossible fraction is clamped (a full cache at worst), never a NaN or a boost.
  EXPECT_NEAR(AcquireInterest(s, {}, 3.0, o), std::exp(-2.0), 1e-12);
  EXPECT_NEAR(AcquireInterest(s, {}, -1.0, o), 1.0, 1e-12);
  EXPECT_NEAR(AcquireInterest(s, {}, std::numeric_limits<double>::quiet_NaN(), o), std::exp(-2.0), 1e-12);
}

TEST(InterestTest, OptionsAreValidated) {
  proto::InterestOptions o = DefaultInterestOptions();
  EXPECT_TRUE(ValidateInterestOptions(o).ok());
  o.set_expected_difference(0.0);
  EXPECT_FALSE(ValidateInterestOptions(o).ok());
  o = DefaultInterestOptions();
  o.set_beta(std::nan(""));
  EXPECT_FALSE(ValidateInterestOptions(o).ok());
}

}  // namespace
}  // namespace rover
