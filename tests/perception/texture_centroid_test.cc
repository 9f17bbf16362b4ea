#include "rover_server/perception/texture_centroid.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace rover {
namespace {

TEST(TextureCentroidTest, FlatWindowHasNoCentroid) {
  const cv::Mat flat(40, 40, CV_8UC1, cv::Scalar(90));
  float du = 7, dv = 7;
  EXPECT_FALSE(TextureCentroidOffset(flat, 20, 20, 3, &du, &dv));
  EXPECT_EQ(du, 0.f);
  EXPECT_EQ(dv, 0.f);
}

TEST(TextureCentroidTest, StepEdgePullsTheCentroidOntoTheEdge) {
  // Columns < 22 at 50, >= 22 at 150: the only difference, 100 on each of the seven rows, lies
  // between x = 21 and x = 22, so the energy's centroid is the outline itself, x = 21.5: +1.5 px
  // from a window centred on x = 20. Rows are alike, so no vertical offset.
  cv::Mat image(40, 40, CV_8UC1, cv::Scalar(50));
  image.colRange(22, 40).setTo(150);
  float du = 0, dv = 0;
  ASSERT_TRUE(TextureCentroidOffset(image, 20, 20, 3, &du, &dv));
  EXPECT_FLOAT_EQ(du, 1.5f);
  EXPECT_FLOAT_EQ(dv, 0.f);
  // The same edge seen as a row: the offset moves to v.
  const cv::Mat transposed = image.t();
  ASSERT_TRUE(TextureCentroidOffset(transposed, 20, 20, 3, &du, &dv));
  EXPECT_FLOAT_EQ(du, 0.f);
  EXPECT_FLOAT_EQ(dv, 1.5f);
}

TEST(TextureCentroidTest, SymmetricTextureStaysCentredAndOffsetsStayInTheWindow) {
  cv::Mat image(40, 40, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) image.at<unsigned char>(y, x) = ((x + y) % 2) * 200;
  float du = 9, dv = 9;
  ASSERT_TRUE(TextureCentroidOffset(image, 20, 20, 3, &du, &dv));
  EXPECT_NEAR(du, 0.f, 1e-6);
  EXPECT_NEAR(dv, 0.f, 1e-6);
  // At the image's corner the window is clipped, never read outside, and the offset stays
  // within half a window (plus half a pixel: a difference sits between its pixels).
  cv::RNG rng(3);
  cv::Mat noise(40, 40, CV_8UC1);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  ASSERT_TRUE(TextureCentroidOffset(noise, 0, 0, 3, &du, &dv));
  EXPECT_GE(du, 0.f);
  EXPECT_LE(du, 3.5f);
  EXPECT_GE(dv, 0.f);
  EXPECT_LE(dv, 3.5f);
}

TEST(TextureCentroidTest, AlongEpipolarIgnoresAnEdgeParallelToTheLine) {
  // The corner of a bright patch (x >= 22, y >= 19) in the window centred on (20, 20): a vertical
  // outline at x = 21.5 on rows 19-23 (across a horizontal epipolar line) and a horizontal rim at
  // y = 18.5 over columns 22-23 (along it). All the energy pulls the point off the outline
  // towards the rim; the energy along the line keeps it on the outline, at its rows' middle.
  cv::Mat image(40, 40, CV_8UC1, cv::Scalar(50));
  image(cv::Rect(22, 19, 18, 21)).setTo(150);
  float du = 0, dv = 0;
  ASSERT_TRUE(TextureCentroidOffset(image, 20, 20, 3, &du, &dv));
  EXPECT_GT(du, 1.6f);
  EXPECT_LT(dv, 0.9f);
  ASSERT_TRUE(TextureCentroidOffsetAlong(image, 20, 20, 3, 1.0, 0.0, &du, &dv));
  EXPECT_FLOAT_EQ(du, 1.5f);
  EXPECT_FLOAT_EQ(dv, 1.0f);
  // Along a vertical line the roles swap: the rim counts, the outline does not.
  ASSERT_TRUE(TextureCentroidOffsetAlong(image, 20, 20, 3, 0.0, 1.0, &du, &dv));
  EXPECT_FLOAT_EQ(dv, -1.5f);
  // With both directions weighted alike it is the plain centroid.
  float pu = 0, pv = 0;
  ASSERT_TRUE(TextureCentroidOffset(image, 20, 20, 3, &pu, &pv));
  ASSERT_TRUE(TextureCentroidOffsetAlong(image, 20, 20, 3, 1.0, 1.0, &du, &dv));
  EXPECT_NEAR(du, pu, 1e-5);
  EXPECT_NEAR(dv, pv, 1e-5);
}

}  // namespace
}  // namespace rover
