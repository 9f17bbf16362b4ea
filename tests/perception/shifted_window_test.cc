#include "rover_server/perception/shifted_window.h"

#include <set>

#include <gtest/gtest.h>

namespace rover {
namespace {

TEST(ShiftedWindowTest, EightDistinctOffsetsOfTheGivenSize) {
  std::set<std::pair<int, int>> seen;
  for (const auto& o : ShiftedWindowOffsets(2)) {
    EXPECT_TRUE(o[0] == -2 || o[0] == 0 || o[0] == 2);
    EXPECT_TRUE(o[1] == -2 || o[1] == 0 || o[1] == 2);
    EXPECT_FALSE(o[0] == 0 && o[1] == 0);
    seen.insert({o[0], o[1]});
  }
  EXPECT_EQ(seen.size(), 8u);
}

TEST(ShiftedWindowTest, APixelSidesWithTheWindowWhoseGreyItShares) {
  // Dark soil (60) left of column 20, a bright rock (200) from it on.
  cv::Mat image(40, 40, CV_8UC1, cv::Scalar(60));
  image(cv::Rect(20, 0, 20, 40)).setTo(200);
  // A rock pixel on the outline sides with the rock (the window shifted right), not the soil.
  EXPECT_TRUE(PixelSidesWithShift(image, 20, 20, 2, 0, 3));
  EXPECT_FALSE(PixelSidesWithShift(image, 20, 20, -2, 0, 3));
  // A soil pixel beside it does not take a window shifted onto the rock.
  EXPECT_FALSE(PixelSidesWithShift(image, 19, 20, 2, 0, 3));
  EXPECT_TRUE(PixelSidesWithShift(image, 19, 20, -2, 0, 3));
  // A vertical shift along the outline sees both sides equally: neither wins.
  EXPECT_FALSE(PixelSidesWithShift(image, 20, 20, 0, 2, 3));
  // Outside the image: no.
  EXPECT_FALSE(PixelSidesWithShift(image, -1, 20, 2, 0, 3));
}

}  // namespace
}  // namespace rover
