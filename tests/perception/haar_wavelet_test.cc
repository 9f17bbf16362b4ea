#include "rover_server/perception/haar_wavelet.h"

#include <random>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace rover {
namespace {

// A hand-worked 4x4 example. Level-1 blocks (a b; c d):
//   top-left [10 20; 30 40]: H = (10+20-30-40)/2 = -20, V = (10-20+30-40)/2 = -10, D = 0, LL = 50
//   top-right [0 0; 0 0]: all zero, LL = 0
//   bottom-left [100 100; 100 100]: LL = 200, details 0
//   bottom-right [8 0; 0 8]: H = 0, V = 0, D = (8-0-0+8)/2 = 8, LL = 8
// Level 2 on LL = [50 0; 200 8]: H = (50+0-200-8)/2 = -79, V = (50-0+200-8)/2 = 121, D = (50-0-200+8)/2 = -71.
cv::Mat Example() {
  return (cv::Mat_<unsigned char>(4, 4) << 10, 20, 0, 0,   //
          30, 40, 0, 0,                                    //
          100, 100, 8, 0,                                  //
          100, 100, 0, 8);
}

TEST(HaarWaveletTest, CoefficientsMatchTheHandWorkedExample) {
  const cv::Mat image = Example();
  const cv::Mat h1 = HaarCoefficients(image, 1, kHaarH), v1 = HaarCoefficients(image, 1, kHaarV),
                d1 = HaarCoefficients(image, 1, kHaarD);
  EXPECT_DOUBLE_EQ(h1.at<double>(0, 0), -20.0);
  EXPECT_DOUBLE_EQ(v1.at<double>(0, 0), -10.0);
  EXPECT_DOUBLE_EQ(d1.at<double>(0, 0), 0.0);
  EXPECT_DOUBLE_EQ(d1.at<double>(1, 1), 8.0);
  EXPECT_DOUBLE_EQ(HaarCoefficients(image, 2, kHaarH).at<double>(0, 0), -79.0);
  EXPECT_DOUBLE_EQ(HaarCoefficients(image, 2, kHaarV).at<double>(0, 0), 121.0);
  EXPECT_DOUBLE_EQ(HaarCoefficients(image, 2, kHaarD).at<double>(0, 0), -71.0);
}

TEST(HaarWaveletTest, ThresholdKeepsOnlyMagnitudesAboveIt) {
  const HaarPyramid p = ComputeHaarPyramid(Example(), 2, 8.0);
  ASSERT_EQ(p.levels.size(), 2u);
  const HaarLevel& l1 = p.levels[0];
  EXPECT_EQ(l1.width, 2);
  EXPECT_EQ(l1.bits[kHaarH][0], 1);  // |-20| > 8
  EXPECT_EQ(l1.bits[kHaarV][0], 1);  // |-10| > 8
  EXPECT_EQ(l1.bits[kHaarD][0], 0);
  EXPECT_EQ(l1.bits[kHaarD][3], 0);  // |8| is not > 8
  EXPECT_EQ(p.levels[1].bits[kHaarV][0], 1);
}

TEST(HaarWaveletTest, IntegerBitsAgreeWithTheFloatingPointTransform) {
  std::mt19937 rng(3);
  cv::Mat image(64, 48, CV_8UC1);
  cv::randu(image, 0, 256);
  const double threshold = 4.0;  // thesis
  const HaarPyramid p = ComputeHaarPyramid(image, 2, threshold);
  for (int level = 1; level <= 2; ++level) {
    for (int c = 0; c < kHaarChannels; ++c) {
      const cv::Mat coefficients = HaarCoefficients(image, level, static_cast<HaarChannel>(c));
      const HaarLevel& l = p.levels[level - 1];
      ASSERT_EQ(coefficients.cols, l.width);
      for (int y = 0; y < l.height; ++y) {
        for (int x = 0; x < l.width; ++x) {
          EXPECT_EQ(l.bits[c][y * l.width + x], std::abs(coefficients.at<double>(y, x)) > threshold ? 1 : 0);
        }
      }
    }
  }
}

TEST(HaarWaveletTest, OddSizesDropTheTrailingRowAndColumn) {
  cv::Mat image(243, 257, CV_8UC1, cv::Scalar(7));
  const HaarPyramid p = ComputeHaarPyramid(image, 2, 4.0);
  EXPECT_EQ(p.levels[0].width, 128);
  EXPECT_EQ(p.levels[0].height, 121);
  EXPECT_EQ(p.levels[1].width, 64);
  EXPECT_EQ(p.levels[1].height, 60);
}

}  // namespace
}  // namespace rover
