// The sky camera's ground truth (thesis 4.3): the committed calibration made from rendered floor-
// mat views (deploy/calibration/sim_sky.textproto) and the cross locator, graded against the
// simulator's true rover positions.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "common/options/options_loader.h"
#include "rover_server/ground_truth/cross_locator.h"
#include "rover_server/ground_truth/sky_calibration.h"
#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/sim_sky_camera.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

proto::SkyCameraCalibration Committed() {
  StatusOr<proto::SkyCameraCalibration> c = ReadSkyCalibration(DefaultDeployDir() + "/calibration/sim_sky.textproto");
  EXPECT_TRUE(c.ok()) << c.status().message();
  return c.ok() ? *c : proto::SkyCameraCalibration{};
}

struct Yard {
  SimWorld world = *SimWorld::LoadFile(DefaultDeployDir() + "/worlds/roaming_yard.textproto");
  std::shared_ptr<RenderScene> scene = std::make_shared<RenderScene>(world);
  std::unique_ptr<SimSkyCamera> sky = std::move(SimSkyCamera::Create(world, scene, DefaultSimSkyCameraOptions(), nullptr)).value();
};

// The calibration reproduces the camera's true floor mapping (SimSkyCamera's, for tests only).
TEST(SkyGroundTruthTest, CalibrationReproducesTheCamerasFloorMapping) {
  const proto::SkyCameraCalibration c = Committed();
  Yard yard;
  double fine_worst = 0, fine2 = 0, cubic_worst = 0, cubic2 = 0, back_worst = 0;
  int n = 0;
  for (double x = 0.3; x <= 5.7; x += 0.1) {
    for (double y = 0.3; y <= 5.7; y += 0.1) {
      const Eigen::Vector3d p(x, y, yard.scene->RenderedGroundHeight(x, y));
      const std::optional<Eigen::Vector2d> px = yard.sky->WorldToPixel(p);
      ASSERT_TRUE(px.has_value());
      const double e = (YardFromPixel(c, *px) - p.head<2>()).norm();
      const Eigen::Vector2d cubic(EvaluatePolynomial(c.x_from_pixel(), 3, px->x(), px->y()),
                                  EvaluatePolynomial(c.y_from_pixel(), 3, px->x(), px->y()));
      const double ec = (cubic - p.head<2>()).norm();
      fine_worst = std::max(fine_worst, e);
      cubic_worst = std::max(cubic_worst, ec);
      fine2 += e * e;
      cubic2 += ec * ec;
      ++n;
      back_worst = std::max(back_worst, (PixelFromYard(c, p.head<2>()) - *px).norm());
    }
  }
  std::printf("floor mapping over the yard: degree-%u fit %.4f m rms %.4f m worst; thesis cubics %.4f m rms %.4f m "
              "worst; yard -> pixel %.3f px worst\n", c.fine_degree(), std::sqrt(fine2 / n), fine_worst, std::sqrt(cubic2 / n),
              cubic_worst, back_worst);
  EXPECT_LT(std::sqrt(fine2 / n), 0.005);
  EXPECT_LT(fine_worst, 0.03);  // in the yard's corners, where the lens squeezes 8 cm into a pixel
  EXPECT_LT(back_worst, 2.0);
  EXPECT_LT(std::sqrt(cubic2 / n), 0.03);  // the thesis's ~5 cm, typically
  EXPECT_NEAR(c.nadir_x_m(), 3.0, 0.05);    // under the lens, give or take the principal point
  EXPECT_NEAR(c.nadir_y_m(), 3.0, 0.05);
}

// Ground truth within 2 cm: the located cross against the simulator's true cross centre, and
// the true rover position under it (which the body's tilt on the relief moves a little).
TEST(SkyGroundTruthTest, LocatedCrossIsWithinTwoCentimetresOfTheTruth) {
  const proto::SkyCameraCalibration c = Committed();
  Yard yard;
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> where(0.5, 5.5), heading(-3.1, 3.1), offset(-0.2, 0.2), turn(-0.25, 0.25);
  double cross2 = 0, cross_worst = 0, pose2 = 0, pose_worst = 0, yaw_worst = 0;
  int n = 0;
  for (int tries = 0; tries < 200 && n < 10; ++tries) {
    const Pose2 truth{where(rng), where(rng), heading(rng)};
    if (!yard.world.RocksNear(truth.x_m, truth.y_m, 0.5).empty()) continue;  // rocks can hide the body
    const Eigen::Isometry3d T_world_rover = PoseOnTerrain(yard.world, truth);
    const cv::Mat image = yard.sky->Render(yard.sky->DefaultOverlay(T_world_rover), 100 + tries);
    // Seeded by an estimate 20 cm and 15 deg off, as a drifting estimate would be.
    const Pose2 seed{truth.x_m + offset(rng), truth.y_m + offset(rng), truth.yaw_rad + turn(rng)};
    StatusOr<RoverFix> fix = LocateRover(image, c, seed, DefaultCrossLocatorOptions());
    ASSERT_TRUE(fix.ok()) << fix.status().message();
    const Eigen::Vector3d cross = SimSkyCamera::CrossCenterWorld(T_world_rover);
    const double e_cross = std::hypot(fix->pose.x_m - cross.x(), fix->pose.y_m - cross.y());
    const double e_pose = std::hypot(fix->pose.x_m - truth.x_m, fix->pose.y_m - truth.y_m);
    const double e_yaw = std::abs(std::remainder(fix->pose.yaw_rad - truth.yaw_rad, 2 * M_PI)) * 180 / M_PI;
    cross2 += e_cross * e_cross;
    pose2 += e_pose * e_pose;
    cross_worst = std::max(cross_worst, e_cross);
    pose_worst = std::max(pose_worst, e_pose);
    yaw_worst = std::max(yaw_worst, e_yaw);
    ++n;
  }
  ASSERT_GE(n, 8);
  std::printf("%d poses: vs the true cross %.4f m rms %.4f m worst; vs the true position %.4f m rms %.4f m worst; "
              "heading worst %.2f deg\n", n, std::sqrt(cross2 / n), cross_worst, std::sqrt(pose2 / n), pose_worst,
              yaw_worst);
  EXPECT_LT(cross_worst, 0.02);
  EXPECT_LT(std::sqrt(pose2 / n), 0.02);
  EXPECT_LT(yaw_worst, 2.0);
}

TEST(SkyGroundTruthTest, NoRoverNearTheSeedIsAnError) {
  Yard yard;
  const cv::Mat image = yard.sky->Render(yard.sky->DefaultOverlay(std::nullopt), 5);
  EXPECT_FALSE(LocateRover(image, Committed(), Pose2{3.0, 3.0, 0.0}, DefaultCrossLocatorOptions()).ok());
}

// The wire message carries the thesis's cubics in the console's order (ground_station's
// EvaluateCubic: 1, a, b, a2, ab, b2, a3, a2b, ab2, b3), so the console draws where the truth is.
TEST(SkyGroundTruthTest, SkyImageMessageCarriesTheCubics) {
  const proto::SkyCameraCalibration c = Committed();
  const proto::SkyImage sky = MakeSkyImage(c, cv::Mat(480, 640, CV_8UC1, cv::Scalar(9)), 1.5);
  ASSERT_EQ(sky.column_from_yard_size(), 10);
  ASSERT_EQ(sky.x_from_pixel_size(), 10);
  EXPECT_EQ(sky.image().width(), 640u);
  auto cubic = [](const google::protobuf::RepeatedField<double>& k, double a, double b) {
    return k[0] + k[1] * a + k[2] * b + k[3] * a * a + k[4] * a * b + k[5] * b * b + k[6] * a * a * a +
           k[7] * a * a * b + k[8] * a * b * b + k[9] * b * b * b;
  };
  for (const Eigen::Vector2d& xy : {Eigen::Vector2d(3.0, 3.0), Eigen::Vector2d(1.0, 4.5), Eigen::Vector2d(5.0, 1.2)}) {
    const Eigen::Vector2d px = PixelFromYard(c, xy);
    EXPECT_NEAR(cubic(sky.column_from_yard(), xy.x(), xy.y()), px.x(), 3.0);
    EXPECT_NEAR(cubic(sky.row_from_yard(), xy.x(), xy.y()), px.y(), 3.0);
    EXPECT_NEAR(cubic(sky.x_from_pixel(), px.x(), px.y()), xy.x(), 0.05);
    EXPECT_NEAR(cubic(sky.y_from_pixel(), px.x(), px.y()), xy.y(), 0.05);
  }
}

TEST(SkyGroundTruthTest, CalibrationFileErrorsNameTheFileAndField) {
  const std::string dir = ::testing::TempDir();
  EXPECT_NE(ReadSkyCalibration(dir + "/none.textproto").status().message().find("none.textproto"), std::string::npos);
  proto::SkyCameraCalibration c = Committed();
  c.mutable_row_from_yard()->RemoveLast();
  const std::string path = dir + "/short.textproto";
  ASSERT_TRUE(WriteSkyCalibration(c, path).ok());
  const Status s = ReadSkyCalibration(path).status();
  EXPECT_NE(s.message().find("short.textproto"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("row_from_yard"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace rover
