#include "rover_server/perception/ncc_matcher.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace rover {
namespace {

cv::Mat Noise(int width, int height, unsigned seed, double blur_sigma = 1.2) {
  cv::Mat image(height, width, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(image, image, cv::Size(0, 0), blur_sigma);
  cv::normalize(image, image, 0, 255, cv::NORM_MINMAX);
  return image;
}

// Eq. 3.2-3.4 derived from first principles, in double precision, straight from the pixels.
double ReferenceScore(const cv::Mat& a, int u1, int v1, const cv::Mat& b, int u2, int v2, int half) {
  double ma = 0, mb = 0;
  const int n = (2 * half + 1) * (2 * half + 1);
  for (int dy = -half; dy <= half; ++dy)
    for (int dx = -half; dx <= half; ++dx) {
      ma += a.at<unsigned char>(v1 + dy, u1 + dx);
      mb += b.at<unsigned char>(v2 + dy, u2 + dx);
    }
  ma /= n;
  mb /= n;
  double cov = 0, va = 0, vb = 0;
  for (int dy = -half; dy <= half; ++dy)
    for (int dx = -half; dx <= half; ++dx) {
      const double x = a.at<unsigned char>(v1 + dy, u1 + dx) - ma, y = b.at<unsigned char>(v2 + dy, u2 + dx) - mb;
      cov += x * y;
      va += x * x;
      vb += y * y;
    }
  return cov / std::sqrt(va * vb);
}

TEST(NccMatcherTest, ScoreEqualsTheFormulaForEveryWindowSize) {
  const cv::Mat left = Noise(80, 60, 1), right = Noise(80, 60, 2);
  std::mt19937 rng(5);
  for (int window : {3, 5, 7, 9, 11}) {
    NccMatcher matcher(left, right, window);
    const int half = window / 2;
    std::uniform_int_distribution<int> ux(half, 79 - half), uy(half, 59 - half);
    for (int i = 0; i < 200; ++i) {
      const int u1 = ux(rng), v1 = uy(rng), u2 = ux(rng), v2 = uy(rng);
      EXPECT_NEAR(matcher.Score(NccMatcher::kLeft, u1, v1, u2, v2), ReferenceScore(left, u1, v1, right, u2, v2, half), 1e-5)
          << "window " << window;
    }
  }
}

TEST(NccMatcherTest, IdenticalWindowsScoreOneAndInvertedScoreMinusOne) {
  const cv::Mat image = Noise(40, 40, 3);
  cv::Mat inverted = 255 - image;
  NccMatcher same(image, image, 7), flipped(image, inverted, 7);
  EXPECT_NEAR(same.Score(NccMatcher::kLeft, 20, 20, 20, 20), 1.0, 1e-6);
  EXPECT_NEAR(flipped.Score(NccMatcher::kLeft, 20, 20, 20, 20), -1.0, 1e-6);
  // Brightness and contrast do not matter to a zero-mean normalized score.
  cv::Mat brighter;
  image.convertTo(brighter, CV_8UC1, 0.5, 60);
  NccMatcher gain(image, brighter, 7);
  EXPECT_NEAR(gain.Score(NccMatcher::kLeft, 20, 20, 20, 20), 1.0, 0.01);
}

TEST(NccMatcherTest, FlatWindowsAreNeverMatched) {
  const cv::Mat flat(40, 40, CV_8UC1, cv::Scalar(90));
  const cv::Mat textured = Noise(40, 40, 4);
  NccMatcher matcher(flat, textured, 7);
  EXPECT_EQ(matcher.Score(NccMatcher::kLeft, 20, 20, 20, 20), -1.0f);
  SearchBand band;
  band.line = {0.0, 1.0, -20.0};
  band.u_min = 5;
  band.u_max = 35;
  EXPECT_FALSE(matcher.Match(NccMatcher::kLeft, 20, 20, band, true).found);
}

TEST(NccMatcherTest, FindsAnIntegerShiftAlongARow) {
  const cv::Mat left = Noise(120, 50, 6);
  cv::Mat right(left.size(), CV_8UC1, cv::Scalar(0));
  left(cv::Rect(13, 0, 107, 50)).copyTo(right(cv::Rect(0, 0, 107, 50)));  // disparity 13
  NccMatcher matcher(left, right, 7);
  SearchBand band;
  band.line = {0.0, 1.0, -25.0};
  band.u_min = 60 - 40;
  band.u_max = 60;
  const NccMatch m = matcher.Match(NccMatcher::kLeft, 60, 25, band, false);
  ASSERT_TRUE(m.found);
  EXPECT_EQ(m.u, 47);
  EXPECT_EQ(m.v, 25);
  EXPECT_NEAR(m.score, 1.0, 1e-6);
  EXPECT_EQ(m.candidates, 41);
}

TEST(NccMatcherTest, SubpixelParabolaRecoversAFractionalShift) {
  // A smooth texture shifted by 4.3 px with bilinear resampling.
  const cv::Mat left = Noise(160, 60, 7, 2.0);
  cv::Mat right;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 4.3, 0, 1, 0);
  // WARP_INVERSE_MAP: right(x, y) = left(x + 4.3, y), so left pixel u matches right u - 4.3.
  cv::warpAffine(left, right, shift, left.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP);
  NccMatcher matcher(left, right, 7);
  double worst = 0.0, total = 0.0;
  int count = 0;
  for (int u = 40; u < 120; u += 7) {
    SearchBand band;
    band.line = {0.0, 1.0, -30.0};
    band.u_min = u - 12;
    band.u_max = u;
    const NccMatch m = matcher.Match(NccMatcher::kLeft, u, 30, band, true);
    ASSERT_TRUE(m.found);
    const double error = std::abs((u - m.u_sub) - 4.3);
    worst = std::max(worst, error);
    total += error;
    ++count;
  }
  // Parabola fits to correlation scores are biased towards integers ("pixel locking"), a known
  // property of eq. 3.5; well under the half pixel an integer search would leave.
  EXPECT_LT(worst, 0.2);
  EXPECT_LT(total / count, 0.1);
}

TEST(NccMatcherTest, BandFollowsASlopedEpipolarLine) {
  // The right image is the left shifted by (-9, +3): the line through the true match has slope.
  const cv::Mat left = Noise(120, 80, 8);
  cv::Mat right(left.size(), CV_8UC1, cv::Scalar(0));
  left(cv::Rect(9, 0, 111, 77)).copyTo(right(cv::Rect(0, 3, 111, 77)));
  NccMatcher matcher(left, right, 7);
  // Line through (u2, v2) = (51, 43) with slope 0.1: v = 0.1 u + 37.9.
  SearchBand band;
  band.line = {0.1, -1.0, 37.9};
  band.u_min = 30;
  band.u_max = 60;
  band.band_rows = 1;
  band.max_row_offset = 10;
  const NccMatch m = matcher.Match(NccMatcher::kLeft, 60, 40, band, true);
  ASSERT_TRUE(m.found);
  EXPECT_EQ(m.u, 51);
  EXPECT_EQ(m.v, 43);
}

}  // namespace
}  // namespace rover
