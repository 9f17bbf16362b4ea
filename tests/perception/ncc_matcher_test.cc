#include "rover_server/perception/ncc_matcher.h"

#include <algorithm>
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

// A sloped band is searched eight candidates at a time (AVX2) with each row's columns found by
// bisection: Match must return exactly the best of Score() over every position the band defines
// (columns in the range plus slack, rows within band_rows of the line's rounded row and within
// max_row_offset of the pixel), the first of equal scores in row-major order, and count them
// all. Lines of both slopes, steep and shallow; every window size; bands wider than a vector.
TEST(NccMatcherTest, SlopedBandsScoreEveryPositionOfTheBandAsScoreDoes) {
  const int width = 160, height = 90;
  const cv::Mat left = Noise(width, height, 41, 0.8);
  const cv::Mat right = Noise(width, height, 42, 0.8);
  std::mt19937 gen(43);
  int searched = 0;
  for (int window : {3, 5, 7, 9, 11}) {
    const NccMatcher matcher(left, right, window);
    const int half = window / 2;
    for (int trial = 0; trial < 150; ++trial) {
      const int u = std::uniform_int_distribution<int>(half, width - 1 - half)(gen);
      const int v = std::uniform_int_distribution<int>(half, height - 1 - half)(gen);
      const double slope = std::uniform_real_distribution<double>(-0.6, 0.6)(gen);
      SearchBand band;
      band.u_min = std::uniform_int_distribution<int>(-5, width - 10)(gen) + 0.3;
      band.u_max = band.u_min + std::uniform_int_distribution<int>(0, 70)(gen);
      // Through about the pixel's row in the middle of the range, as epipolar lines are.
      const double middle = 0.5 * (band.u_min + band.u_max);
      band.line = {slope, -1.0, v + std::uniform_real_distribution<double>(-2.0, 2.0)(gen) - slope * middle};
      band.band_rows = std::uniform_int_distribution<int>(0, 3)(gen);
      band.slack_cols = std::uniform_int_distribution<int>(0, 4)(gen);
      band.max_row_offset = std::uniform_int_distribution<int>(0, 12)(gen);
      const NccMatch m = matcher.Match(NccMatcher::kLeft, u, v, band, false);
      float best = -2.0f;
      int best_u = -1, best_v = -1, positions = 0;
      const int col_lo = std::max(half, static_cast<int>(std::ceil(band.u_min)) - band.slack_cols);
      const int col_hi = std::min(width - 1 - half, static_cast<int>(std::floor(band.u_max)) + band.slack_cols);
      for (int row = std::max(half, v - band.max_row_offset); row <= std::min(height - 1 - half, v + band.max_row_offset);
           ++row) {
        for (int c = col_lo; c <= col_hi; ++c) {
          if (std::abs(static_cast<int>(std::floor(band.line.RowAt(c) + 0.5)) - row) > band.band_rows) continue;
          ++positions;
          const float s = matcher.Score(NccMatcher::kLeft, u, v, c, row);
          if (s > best) {
            best = s;
            best_u = c;
            best_v = row;
          }
        }
      }
      ASSERT_EQ(m.found, positions > 0) << "window " << window << " trial " << trial;
      if (!m.found) continue;
      ++searched;
      EXPECT_EQ(m.candidates, positions) << "window " << window << " trial " << trial;
      EXPECT_EQ(m.score, best) << "window " << window << " trial " << trial;
      EXPECT_EQ(m.u, best_u) << "window " << window << " trial " << trial;
      EXPECT_EQ(m.v, best_v) << "window " << window << " trial " << trial;
    }
  }
  EXPECT_GT(searched, 500);
}

}  // namespace
}  // namespace rover

namespace rover {
namespace {

// MatchRowRun shares column products along a row (and, for eight disparities with AVX2, reads
// both images' rows interleaved in pairs): it must give every point what Match() gives it over
// the same row and range, for every window size, run shape and depth (8 takes the AVX2 path,
// 9-16 and wider the portable ones), near the image's edges and rows included.
TEST(NccMatcherTest, RowRunsGiveTheSameMatchesAsPointByPointSearch) {
  const int width = 120, height = 60;
  const cv::Mat left = Noise(width, height, 31);
  cv::Mat right(height, width, CV_8UC1);
  // Disparity 6 to 13 across the image, plus noise, so that best scores fall inside and at the
  // edges of the searched ranges.
  cv::RNG rng(32);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int d = 6 + (x * 8) / width;
      right.at<unsigned char>(y, x) = cv::saturate_cast<unsigned char>(
          left.at<unsigned char>(y, std::min(width - 1, x + d)) + rng.gaussian(6.0));
    }
  std::mt19937 gen(33);
  int compared = 0;
  for (int window : {3, 5, 7, 9}) {
    const NccMatcher matcher(left, right, window);
    const int half = window / 2;
    for (int trial = 0; trial < 300; ++trial) {
      const int v = std::uniform_int_distribution<int>(half, height - 1 - half)(gen);
      const int count = std::uniform_int_distribution<int>(1, 40)(gen);
      const int depth = std::vector<int>{3, 5, 8, 8, 8, 12, 16, 30}[trial % 8];
      const int d_lo = std::uniform_int_distribution<int>(0, 10)(gen), d_hi = d_lo + depth - 1;
      std::vector<int> us, lo_each, hi_each;
      int u = std::uniform_int_distribution<int>(half, width / 2)(gen);
      for (int k = 0; k < count && u < width - half; ++k) {
        us.push_back(u);
        const int a = std::uniform_int_distribution<int>(d_lo, d_hi)(gen);
        const int b = std::uniform_int_distribution<int>(d_lo, d_hi)(gen);
        lo_each.push_back(std::min(a, b));
        hi_each.push_back(std::max(a, b));
        u += std::uniform_int_distribution<int>(1, 3)(gen);
      }
      const bool per_point = trial % 2 == 1;
      // Without subpixel or without the runner-up now and then (the runner-up is then not
      // tracked, and not compared).
      const bool subpixel = trial % 5 != 3, runner_up = trial % 7 != 5;
      // Every entry is written, none merely left as it was: a stale one must not survive.
      NccMatch stale;
      stale.found = true;
      stale.u = stale.v = -7;
      stale.u_sub = stale.v_sub = -7.5f;
      stale.score = stale.runner_up = stale.sharpness = 9.0f;
      stale.candidates = 99;
      std::vector<NccMatch> run(us.size(), stale);
      matcher.MatchRowRun(v, us.data(), static_cast<int>(us.size()), d_lo, d_hi, per_point ? lo_each.data() : nullptr,
                          per_point ? hi_each.data() : nullptr, subpixel, runner_up, run.data());
      for (std::size_t k = 0; k < us.size(); ++k) {
        SearchBand band;
        band.line = {0.0, 1.0, -static_cast<double>(v)};
        band.u_min = us[k] - (per_point ? hi_each[k] : d_hi);
        band.u_max = us[k] - (per_point ? lo_each[k] : d_lo);
        band.max_row_offset = 0;
        const NccMatch one = matcher.Match(NccMatcher::kLeft, us[k], v, band, subpixel, runner_up);
        ASSERT_EQ(run[k].found, one.found) << "window " << window << " u " << us[k] << " v " << v;
        if (!one.found) {
          EXPECT_EQ(run[k].candidates, 0);
          EXPECT_EQ(run[k].score, -1.0f);
          continue;
        }
        ++compared;
        EXPECT_EQ(run[k].u, one.u) << "window " << window << " u " << us[k] << " v " << v << " depth " << depth;
        EXPECT_EQ(run[k].v, v);
        EXPECT_EQ(run[k].v_sub, static_cast<float>(v));
        EXPECT_EQ(run[k].candidates, one.candidates);
        EXPECT_NEAR(run[k].score, one.score, 1e-5f);
        EXPECT_NEAR(run[k].u_sub, one.u_sub, 1e-3f);
        if (runner_up) EXPECT_NEAR(run[k].runner_up, one.runner_up, 1e-5f);
        EXPECT_NEAR(run[k].sharpness, one.sharpness, 1e-4f);
      }
    }
  }
  EXPECT_GT(compared, 10000);
}

}  // namespace
}  // namespace rover
