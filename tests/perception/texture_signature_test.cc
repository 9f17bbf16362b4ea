#include "rover_server/perception/texture_signature.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace rover {
namespace {

TextureField Field(const cv::Mat& image) {
  return TextureField(ComputeHaarPyramid(image, 2, 4.0), {8, 4});
}

// Plain soil (grey 100), 64 rows by `cols`, with a textured "rock" (a one-pixel checkerboard of
// 220 / 20) over the columns [x0, x1).
cv::Mat SoilWithRock(int cols, int x0, int x1) {
  cv::Mat image(64, cols, CV_8UC1, cv::Scalar(100));
  for (int y = 0; y < 64; ++y)
    for (int x = x0; x < x1; ++x) image.at<unsigned char>(y, x) = ((x + y) % 2) ? 220 : 20;
  return image;
}

TEST(TextureSignatureTest, FlatImageHasZeroSignature) {
  const cv::Mat flat(64, 64, CV_8UC1, cv::Scalar(120));
  const TextureSignature s = Field(flat).At(32, 32);
  for (double c : s.channel) EXPECT_DOUBLE_EQ(c, 0.0);
}

TEST(TextureSignatureTest, OnePixelCheckerboardFiresOnlyTheDiagonalChannelAtLevelOne) {
  cv::Mat board(64, 64, CV_8UC1);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) board.at<unsigned char>(y, x) = ((x + y) % 2) ? 200 : 50;
  const TextureSignature s = Field(board).At(32, 32);
  // Level 1: D = (a - b - c + d) / 2 = 150 everywhere; H = V = 0. Level 2 sees flat LL: nothing.
  // Eq. 3.1 averages the two levels: D = (1 + 0) / 2.
  EXPECT_DOUBLE_EQ(s.channel[kHaarD], 0.5);
  EXPECT_DOUBLE_EQ(s.channel[kHaarH], 0.0);
  EXPECT_DOUBLE_EQ(s.channel[kHaarV], 0.0);
}

TEST(TextureSignatureTest, HorizontalStripesFireTheHorizontalChannel) {
  cv::Mat stripes(64, 64, CV_8UC1);
  for (int y = 0; y < 64; ++y) stripes.row(y).setTo((y % 2) ? 200 : 50);
  const TextureSignature s = Field(stripes).At(30, 30);
  EXPECT_GT(s.channel[kHaarH], 0.4);
  EXPECT_DOUBLE_EQ(s.channel[kHaarV], 0.0);
}

TEST(TextureSignatureTest, WindowsSpanSixteenPixelsAtBothLevels) {
  // Texture only in x in [40, 56): a point 9 px left of it sees none of it, 8 px left sees some.
  const TextureField field = Field(SoilWithRock(96, 40, 56));
  EXPECT_DOUBLE_EQ(field.At(24, 32).channel[kHaarD], 0.0);  // window [16, 32) pixels
  EXPECT_GT(field.At(34, 32).channel[kHaarD], 0.0);         // window [26, 42)
}

TEST(TextureSignatureTest, MeanSignatureAveragesThePatches) {
  const TextureField field = Field(SoilWithRock(64, 0, 32));
  const TextureSignature textured = MeanSignature(field, {{0, 0, 16, 64}}, 4);
  const TextureSignature plain = MeanSignature(field, {{48, 0, 64, 64}}, 4);
  EXPECT_GT(textured.channel[kHaarD], 0.4);
  EXPECT_DOUBLE_EQ(plain.channel[kHaarD], 0.0);
}

TEST(TextureSignatureTest, MedianSignatureIgnoresARockCoveringLessThanHalfThePatches) {
  // Plain soil with a textured "rock" over a third of the patch's columns: the mean takes a third
  // of the rock's texture, the median stays the soil's.
  const TextureField field = Field(SoilWithRock(96, 0, 32));
  const std::vector<PixelBox> patch = {{0, 0, 96, 64}};
  EXPECT_GT(MeanSignature(field, patch, 4).channel[kHaarD], 0.1);
  EXPECT_DOUBLE_EQ(MedianSignature(field, patch, 4).channel[kHaarD], 0.0);
  EXPECT_DOUBLE_EQ(MedianSignature(field, {}, 4).channel[kHaarD], 0.0);  // no samples: zero, as the mean
}

TEST(TextureSignatureTest, AGroundTextureCapLeavesARockFillingThePatchesOut) {
  // A textured "rock" over two thirds of the patch: even the median takes it for the ground. With
  // a cap between the soil's signature (0) and the rock's, the rock's samples are left out and the
  // ground is the soil's; with every sample over the cap the ground is smooth (zero).
  const TextureField field = Field(SoilWithRock(96, 0, 64));
  const std::vector<PixelBox> patch = {{0, 0, 96, 64}};
  ASSERT_GT(MedianSignature(field, patch, 4).channel[kHaarD], 0.4);
  EXPECT_DOUBLE_EQ(MedianSignature(field, patch, 4, 0.3).channel[kHaarD], 0.0);
  // The mean keeps the samples that straddle the rock's edge below the cap (measured 0.047).
  EXPECT_LT(MeanSignature(field, patch, 4, 0.3).channel[kHaarD], 0.1);
  EXPECT_GT(MeanSignature(field, patch, 4).channel[kHaarD], 0.3);
  const std::vector<PixelBox> rock_only = {{0, 0, 40, 64}};
  EXPECT_DOUBLE_EQ(MedianSignature(field, rock_only, 4, 0.3).channel[kHaarD], 0.0);
  EXPECT_DOUBLE_EQ(MeanSignature(field, rock_only, 4, 0.3).channel[kHaarD], 0.0);
  // A cap above the rock's texture changes nothing.
  EXPECT_DOUBLE_EQ(MedianSignature(field, patch, 4, 3.0).channel[kHaarD],
                   MedianSignature(field, patch, 4).channel[kHaarD]);
}

}  // namespace
}  // namespace rover
