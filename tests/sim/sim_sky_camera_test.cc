#include "rover_server/sim/sim_sky_camera.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "rover_server/sim/calibration_targets.h"
#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/rover_body.h"
#include "tests/sim/sim_test_worlds.h"

namespace rover {
namespace {

using testing::RoamingYard;

// Intensity-weighted centroid of the pixels brighter than `threshold` within `radius_px` of `near`.
Eigen::Vector2d BrightCentroid(const cv::Mat& image, const Eigen::Vector2d& near, int radius_px, int threshold,
                               double* weight_out = nullptr) {
  double sw = 0, sx = 0, sy = 0;
  const int u0 = static_cast<int>(std::lround(near.x())), v0 = static_cast<int>(std::lround(near.y()));
  for (int v = std::max(0, v0 - radius_px); v <= std::min(image.rows - 1, v0 + radius_px); ++v) {
    for (int u = std::max(0, u0 - radius_px); u <= std::min(image.cols - 1, u0 + radius_px); ++u) {
      const double w = std::max(0, image.at<std::uint8_t>(v, u) - threshold);
      sw += w;
      sx += w * u;
      sy += w * v;
    }
  }
  if (weight_out) *weight_out = sw;
  return sw > 0 ? Eigen::Vector2d(sx / sw, sy / sw) : Eigen::Vector2d(-1, -1);
}

struct SkyFixture {
  SimWorld world = RoamingYard();
  std::shared_ptr<RenderScene> scene = std::make_shared<RenderScene>(world);
  std::unique_ptr<SimSkyCamera> sky;
  explicit SkyFixture(std::function<std::optional<Pose2>()> pose = nullptr) {
    StatusOr<std::unique_ptr<SimSkyCamera>> made =
        SimSkyCamera::Create(world, scene, DefaultSimSkyCameraOptions(), pose);
    EXPECT_TRUE(made.ok()) << made.status().message();
    sky = std::move(made).value();
  }
};

TEST(SimSkyCameraTest, RoverCrossCentreIsWhereTheMappingPutsTheTruePosition) {
  Pose2 pose;
  SkyFixture f([&pose]() -> std::optional<Pose2> { return pose; });
  int checked = 0;
  for (const Pose2& p : {f.world.start_pose(), Pose2{2.2, 4.6, 1.0}, Pose2{4.8, 4.4, -2.0}, Pose2{3.4, 1.1, 0.4},
                         Pose2{1.0, 2.6, 2.9}}) {
    // Clear ground around the rover, so nothing but the cross is white near it.
    if (!f.world.RocksNear(p.x_m, p.y_m, 0.45).empty()) continue;
    pose = p;
    StatusOr<cv::Mat> image = f.sky->Capture();
    ASSERT_TRUE(image.ok());
    ASSERT_EQ(image->size(), cv::Size(640, 480));
    const Eigen::Vector3d cross = SimSkyCamera::CrossCenterWorld(PoseOnTerrain(f.world, p));
    EXPECT_NEAR(cross.x(), p.x_m, 0.01);  // the cross sits over the rover's position
    EXPECT_NEAR(cross.y(), p.y_m, 0.01);
    const std::optional<Eigen::Vector2d> expected = f.sky->WorldToPixel(cross);
    ASSERT_TRUE(expected.has_value());
    double weight = 0;
    const Eigen::Vector2d found = BrightCentroid(*image, *expected, 16, 200, &weight);
    EXPECT_GT(weight, 1000.0);  // the cross is there at all
    std::printf("rover at %.1f,%.1f: cross found %.2f px from the mapped true position\n", p.x_m, p.y_m, (found - *expected).norm());
    EXPECT_LT((found - *expected).norm(), 1.0) << "pose " << p.x_m << "," << p.y_m;
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

TEST(SimSkyCameraTest, WorldToPixelAndPixelToGroundAreInverse) {
  SkyFixture f;
  for (const Eigen::Vector2d& xy : {Eigen::Vector2d(0.3, 0.4), Eigen::Vector2d(3.0, 3.0), Eigen::Vector2d(5.9, 5.7)}) {
    const Eigen::Vector3d p(xy.x(), xy.y(), f.scene->RenderedGroundHeight(xy.x(), xy.y()));
    const std::optional<Eigen::Vector2d> px = f.sky->WorldToPixel(p);
    ASSERT_TRUE(px.has_value());
    const std::optional<Eigen::Vector3d> back = f.sky->PixelToGround(*px);
    ASSERT_TRUE(back.has_value());
    EXPECT_LT((*back - p).norm(), 1e-3);
  }
  // North up: +y in the world runs up the image, +x to the right.
  const Eigen::Vector2d centre = *f.sky->WorldToPixel({3.0, 3.0, 0.0});
  EXPECT_LT(f.sky->WorldToPixel({3.0, 4.0, 0.0})->y(), centre.y() - 50);
  EXPECT_GT(f.sky->WorldToPixel({4.0, 3.0, 0.0})->x(), centre.x() + 50);
}

TEST(SimSkyCameraTest, TheWholeYardIsInView) {
  SkyFixture f;
  for (double x : {0.0, 6.0}) {
    for (double y : {0.0, 6.0}) EXPECT_TRUE(f.sky->WorldToPixel({x, y, 0.0}).has_value()) << x << "," << y;
  }
}

// Thesis 4.3: the 9 x 9 mat of 2 cm dots on the floor. Each rendered dot's centroid is where the
// exact mapping projects its centre, to a fraction of a pixel: the fixture a sky-camera
// calibration is fitted to.
TEST(SimSkyCameraTest, FloorDotMatDotsAppearWhereTheMappingProjectsThem) {
  SkyFixture f;
  int mats = 0;
  for (const Pose2& mat_pose : {Pose2{3.0, 3.0, 0.0}, Pose2{1.0, 5.0, 0.3}, Pose2{4.6, 4.6, 0.5}, Pose2{1.4, 2.2, -0.4},
                                Pose2{5.0, 1.0, 1.2}}) {
    // Rocks would poke through the mat: lay it on clear floor, as one would in the lab.
    if (!f.world.RocksNear(mat_pose.x_m, mat_pose.y_m, 0.65).empty()) continue;
    ++mats;
    FloorDotMat mat;
    mat.T_world_mat = mat_pose;
    const cv::Mat image = RenderSkyCalibrationView(*f.sky, mat, 3);
    const std::vector<Eigen::Vector3d> centers = FloorDotMatCentersWorld(*f.scene, mat);
    ASSERT_EQ(centers.size(), 81u);
    // Detect the dots as a calibration would: small bright blobs on the black mat (the floor
    // around the mat is one big blob and is dropped), each at its intensity-weighted centroid.
    cv::Mat labels, stats, unused;
    const int n = cv::connectedComponentsWithStats(image > 35, labels, stats, unused, 4);
    std::vector<Eigen::Vector3d> sums(n, Eigen::Vector3d::Zero());
    for (int v = 0; v < image.rows; ++v) {
      for (int u = 0; u < image.cols; ++u) {
        const int l = labels.at<int>(v, u);
        const double w = image.at<std::uint8_t>(v, u) - 10.0;
        sums[l] += Eigen::Vector3d(w * u, w * v, w);
      }
    }
    std::vector<Eigen::Vector2d> dots;
    for (int l = 1; l < n; ++l) {
      if (stats.at<int>(l, cv::CC_STAT_AREA) <= 12)
        dots.emplace_back(sums[l].x() / sums[l].z(), sums[l].y() / sums[l].z());
    }
    double worst = 0;
    for (const Eigen::Vector3d& c : centers) {
      const std::optional<Eigen::Vector2d> px = f.sky->WorldToPixel(c);
      ASSERT_TRUE(px.has_value());
      double nearest = 1e9;
      for (const Eigen::Vector2d& d : dots) nearest = std::min(nearest, (d - *px).norm());
      worst = std::max(worst, nearest);
    }
    std::printf("mat at %.1f,%.1f: worst dot %.3f px from its projection\n", mat_pose.x_m, mat_pose.y_m, worst);
    EXPECT_LT(worst, 0.35) << "mat at " << mat_pose.x_m << "," << mat_pose.y_m;
  }
  EXPECT_GE(mats, 2);
}

}  // namespace
}  // namespace rover
