#include "rover_server/sim/stereo_renderer.h"

#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "rover_server/sim/render_scene.h"
#include "rover_server/sim/rover_body.h"
#include "tests/sim/sim_test_worlds.h"

namespace rover {
namespace {

using testing::AddRock;
using testing::Build;
using testing::FlatYardSpec;
using testing::RoamingYard;

std::unique_ptr<StereoRenderer> MakeRenderer(const SimWorld& world) {
  StatusOr<std::unique_ptr<StereoRenderer>> renderer = StereoRenderer::Create(world, DefaultSimStereoOptions());
  EXPECT_TRUE(renderer.ok()) << renderer.status().message();
  return std::move(renderer).value();
}

Eigen::Vector3d PointAt(const SimCameraView& view, int u, int v) {
  const cv::Vec3f p = view.points_cam_m.at<cv::Vec3f>(v, u);
  return {p[0], p[1], p[2]};
}

TEST(StereoRendererTest, SameSeedGivesTheSameImagesBitForBit) {
  const SimWorld world = RoamingYard();
  auto renderer = MakeRenderer(world);
  const Eigen::Isometry3d pose = PoseOnTerrain(world, world.start_pose());
  const StereoRender a = renderer->Render(pose, StereoResolution::kSubsampled, 5);
  const StereoRender b = renderer->Render(pose, StereoResolution::kSubsampled, 5);
  const StereoRender c = renderer->Render(pose, StereoResolution::kSubsampled, 6);
  EXPECT_EQ(cv::norm(a.left.image, b.left.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.right.image, b.right.image, cv::NORM_INF), 0.0);
  // Another seed: other noise on the same scene.
  EXPECT_GT(cv::norm(a.left.image, c.left.image, cv::NORM_L1), 0.2 * a.left.image.total());
  EXPECT_LT(cv::norm(a.left.image, c.left.image, cv::NORM_L1), 3.0 * a.left.image.total());
  EXPECT_EQ(cv::norm(a.left.range_m, c.left.range_m, cv::NORM_INF | cv::NORM_RELATIVE), 0.0);
  // The two cameras draw independent noise: their difference is not a constant pattern.
  EXPECT_NE(cv::norm(a.left.image, a.right.image, cv::NORM_INF), 0.0);
}

TEST(StereoRendererTest, ImagesHaveTheThesisSizesAndRenderNativelyAtEach) {
  const SimWorld world = RoamingYard();
  auto renderer = MakeRenderer(world);
  const Eigen::Isometry3d pose = PoseOnTerrain(world, world.start_pose());
  const StereoRender half = renderer->Render(pose, StereoResolution::kSubsampled, 1);
  const StereoRender full = renderer->Render(pose, StereoResolution::kFull, 1);
  EXPECT_EQ(half.left.image.size(), cv::Size(256, 243));
  EXPECT_EQ(full.left.image.size(), cv::Size(512, 486));
  EXPECT_EQ(half.left.image.type(), CV_8UC1);
  EXPECT_EQ(half.left.points_cam_m.type(), CV_32FC3);
  // Automatic gain brings the mean near its target.
  EXPECT_NEAR(cv::mean(half.left.image)[0], DefaultSimStereoOptions().gain_target_mean_dn(), 3.0);
  EXPECT_NEAR(cv::mean(full.right.image)[0], DefaultSimStereoOptions().gain_target_mean_dn(), 3.0);
}

// Every pixel's truth point lies on its own ray: Project(point) is the pixel centre. This is what
// "rendered in distorted coordinates through the camera model" means.
TEST(StereoRendererTest, TruthPointsProjectBackToTheirPixelThroughTheLens) {
  const SimWorld world = RoamingYard();
  auto renderer = MakeRenderer(world);
  for (StereoResolution resolution : {StereoResolution::kSubsampled, StereoResolution::kFull}) {
    const StereoRender render = renderer->Render(PoseOnTerrain(world, {3.0, 3.0, 0.3}), resolution, 1);
    const StereoRig& rig = renderer->rig(resolution);
    for (const auto& [view, camera] : {std::pair{&render.left, &rig.left}, std::pair{&render.right, &rig.right}}) {
      double worst_px = 0.0;
      int checked = 0;
      for (int v = 0; v < view->image.rows; v += 3) {
        for (int u = 0; u < view->image.cols; u += 3) {
          const Eigen::Vector3d p = PointAt(*view, u, v);
          if (!p.allFinite()) continue;
          worst_px = std::max(worst_px, (camera->Project(p) - Eigen::Vector2d(u, v)).norm());
          EXPECT_NEAR(p.norm(), view->range_m.at<float>(v, u), 1e-4 * p.norm());
          ++checked;
        }
      }
      EXPECT_GT(checked, view->image.total() / 9 / 3);
      EXPECT_LT(worst_px, 0.01);
    }
  }
}

// Rendered truth is the world's surface: ground points at GroundHeight, rock points on their
// ellipsoid, and tops (upward-facing rock points, open ground) at SurfaceHeight, all to < 1 mm.
TEST(StereoRendererTest, TruthPointsLieOnTheWorldSurface) {
  const SimWorld world = RoamingYard();
  auto renderer = MakeRenderer(world);
  int soil = 0, rock = 0, tops = 0;
  for (const Pose2& pose : {world.start_pose(), Pose2{3.0, 3.0, 0.3}, Pose2{5.0, 1.5, 2.5}}) {
    const StereoRender render = renderer->Render(PoseOnTerrain(world, pose), StereoResolution::kSubsampled, 1);
    for (const SimCameraView* view : {&render.left, &render.right}) {
      for (int v = 0; v < view->image.rows; ++v) {
        for (int u = 0; u < view->image.cols; ++u) {
          const int id = view->id.at<std::int32_t>(v, u);
          const Eigen::Vector3d p_cam = PointAt(*view, u, v);
          if (id == kSkyId) {
            EXPECT_FALSE(p_cam.allFinite());
            continue;
          }
          const Eigen::Vector3d p = view->T_world_cam * p_cam;
          if (!world.InsideYard(p.x(), p.y())) continue;
          std::uint32_t top_id = 0;
          const double surface = world.SurfaceHeight(p.x(), p.y(), &top_id);
          if (id == kSoilId) {
            ++soil;
            ASSERT_NEAR(p.z(), world.GroundHeight(p.x(), p.y()), 1e-3) << "soil pixel " << u << "," << v;
            // Open ground is the surface; under a rock's bulge the rock's top is above it.
            if (top_id == 0) {
              ASSERT_NEAR(p.z(), surface, 1e-3);
              ++tops;
            } else {
              ASSERT_LT(p.z(), surface);
            }
            continue;
          }
          ++rock;
          const RockModel* model = world.FindRock(static_cast<std::uint32_t>(id));
          ASSERT_NE(model, nullptr);
          // On the ellipsoid: the implicit function is 1 to within 1 mm of radial distance.
          const Eigen::Vector3d q =
              Eigen::AngleAxisd(-model->yaw_rad, Eigen::Vector3d::UnitZ()) * (p - model->center_m);
          const double implicit = q.cwiseQuotient(model->radii_m).norm();
          ASSERT_NEAR(implicit, 1.0, 1e-3 / model->radii_m.minCoeff());
          ASSERT_GT(p.z(), world.GroundHeight(p.x(), p.y()) - 1e-3);  // not below the ground
          if (model->NormalAt(p).z() > 0.05) {
            ASSERT_NEAR(p.z(), surface, 1e-3);
            ASSERT_EQ(top_id, model->id);
            ++tops;
          }
        }
      }
    }
  }
  // Enough of each kind that the test means something.
  EXPECT_GT(soil, 100000);
  EXPECT_GT(rock, 1000);
  EXPECT_GT(tops, 100000);
}

TEST(StereoRendererTest, RockInFrontOfTheRoverAppearsWhereTheCameraModelProjectsIt) {
  proto::World spec = FlatYardSpec();
  // The rover at (1, 3) facing +x; a 12 cm rock 1.2 m ahead and 0.25 m to its left.
  proto::Rock* rock = AddRock(&spec, 2.2, 3.25, 0.12, 0.09);
  rock->set_id(7);
  const SimWorld world = Build(spec);
  auto renderer = MakeRenderer(world);
  const RockModel& model = *world.FindRock(7);
  for (StereoResolution resolution : {StereoResolution::kSubsampled, StereoResolution::kFull}) {
    const StereoRender render = renderer->Render(PoseOnTerrain(world, {1.0, 3.0, 0.0}), resolution, 1);
    const StereoRig& rig = renderer->rig(resolution);
    for (const auto& [view, camera] : {std::pair{&render.left, &rig.left}, std::pair{&render.right, &rig.right}}) {
      const Eigen::Isometry3d T_cam_world = view->T_world_cam.inverse();
      // The rock's centre and top project onto rock pixels...
      for (const Eigen::Vector3d& p :
           {model.center_m, Eigen::Vector3d(model.center_m + Eigen::Vector3d(0, 0, 0.8 * model.radii_m.z()))}) {
        const Eigen::Vector2d px = camera->Project(T_cam_world * p);
        ASSERT_TRUE(camera->InImage(px));
        EXPECT_EQ(
            view->id.at<std::int32_t>(static_cast<int>(std::lround(px.y())), static_cast<int>(std::lround(px.x()))), 7);
      }
      // ...points beside it at its distance onto soil.
      for (double side : {-1.0, 1.0}) {
        const Eigen::Vector3d beside =
            model.center_m + Eigen::Vector3d(0.0, side * 2.5 * model.radii_m.y(), -model.center_m.z());
        const Eigen::Vector2d px = camera->Project(T_cam_world * beside);
        ASSERT_TRUE(camera->InImage(px));
        EXPECT_EQ(
            view->id.at<std::int32_t>(static_cast<int>(std::lround(px.y())), static_cast<int>(std::lround(px.x()))),
            kSoilId);
      }
      // The silhouette's centroid is close to the projected centre (within a few pixels: it is
      // the visible upper part, not the whole ellipsoid).
      cv::Mat mask = view->id == 7;
      const cv::Moments m = cv::moments(mask, true);
      ASSERT_GT(m.m00, 20.0);
      const Eigen::Vector2d centroid(m.m10 / m.m00, m.m01 / m.m00);
      const Eigen::Vector2d projected = camera->Project(T_cam_world * model.center_m);
      EXPECT_LT((centroid - projected).norm(), 0.15 * std::sqrt(m.m00));
    }
  }
}

TEST(StereoRendererTest, LeftAndRightSeeOnePointWhereTheRigSays) {
  const SimWorld world = RoamingYard();
  auto renderer = MakeRenderer(world);
  const StereoRender render = renderer->Render(PoseOnTerrain(world, {3.0, 3.0, 0.3}), StereoResolution::kSubsampled, 1);
  const StereoRig& rig = renderer->rig(StereoResolution::kSubsampled);
  // The cameras' poses differ by exactly the rig's R, T.
  const Eigen::Isometry3d T_right_left = render.right.T_world_cam.inverse() * render.left.T_world_cam;
  EXPECT_NEAR((T_right_left.linear() - rig.R_right_left).norm(), 0.0, 1e-12);
  EXPECT_NEAR((T_right_left.translation() - rig.T_right_left_m).norm(), 0.0, 1e-12);
  // A point seen by the left camera, carried by R, T into the right camera and projected, lands on
  // a right pixel that sees the same point (unless something occludes it from the right).
  int consistent = 0, total = 0;
  for (int v = 2; v < render.left.image.rows - 2; v += 2) {
    for (int u = 2; u < render.left.image.cols - 2; u += 2) {
      const Eigen::Vector3d p_left = PointAt(render.left, u, v);
      if (!p_left.allFinite() || p_left.norm() > 5.0) continue;
      const Eigen::Vector3d p_right = rig.R_right_left * p_left + rig.T_right_left_m;
      if (p_right.z() <= 0.0) continue;
      const Eigen::Vector2d px = rig.right.Project(p_right);
      if (!rig.right.InImage(px)) continue;
      ++total;
      const Eigen::Vector3d seen =
          PointAt(render.right, static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
      if (!seen.allFinite()) continue;
      // Nearest pixel centre: within its footprint (half a pixel, 1 px of slack for slopes).
      const double footprint_m = 1.5 * p_right.norm() / rig.right.fx();
      if ((seen - p_right).norm() < 3.0 * footprint_m) ++consistent;
    }
  }
  EXPECT_GT(total, 3000);
  EXPECT_GT(consistent, 0.97 * total);
}

// Thesis 3.1.1-3.1.2: a level-2 Haar decomposition with outputs thresholded at 4 fires on rocks
// and much less on soil. Orthonormal 2D Haar: LL = (a+b+c+d)/2, details (a-b+c-d)/2, (a+b-c-d)/2,
// (a-b-c+d)/2 over each 2x2 block; level 2 repeats on LL.
struct HaarCounts {
  int rock_fired = 0, rock_total = 0, soil_fired = 0, soil_total = 0;
};

void CountHaar(const SimCameraView& view, HaarCounts* counts) {
  const int w = view.image.cols & ~3, h = view.image.rows & ~3;
  cv::Mat ll;
  view.image(cv::Rect(0, 0, w, h)).convertTo(ll, CV_32F);
  cv::Mat ids = view.id(cv::Rect(0, 0, w, h));
  for (int level = 1; level <= 2; ++level) {
    const int block = 1 << level;
    cv::Mat next(ll.rows / 2, ll.cols / 2, CV_32F);
    for (int j = 0; j < next.rows; ++j) {
      for (int i = 0; i < next.cols; ++i) {
        const float a = ll.at<float>(2 * j, 2 * i), b = ll.at<float>(2 * j, 2 * i + 1);
        const float c = ll.at<float>(2 * j + 1, 2 * i), d = ll.at<float>(2 * j + 1, 2 * i + 1);
        next.at<float>(j, i) = 0.5f * (a + b + c + d);
        // The image pixels this coefficient covers: all one rock, or all soil?
        const int first = ids.at<std::int32_t>(j * block, i * block);
        bool uniform = true;
        for (int y = 0; y < block && uniform; ++y) {
          for (int x = 0; x < block && uniform; ++x)
            uniform = ids.at<std::int32_t>(j * block + y, i * block + x) == first;
        }
        if (!uniform || first == kSkyId) continue;
        const int fired = (std::abs(0.5f * (a - b + c - d)) > 4.0f) + (std::abs(0.5f * (a + b - c - d)) > 4.0f) +
                          (std::abs(0.5f * (a - b - c + d)) > 4.0f);
        if (first > 0) {
          counts->rock_fired += fired;
          counts->rock_total += 3;
        } else {
          counts->soil_fired += fired;
          counts->soil_total += 3;
        }
      }
    }
    ll = next;
  }
}

TEST(StereoRendererTest, HaarTextureOperatorFiresOnRocksMuchMoreThanOnSoil) {
  const SimWorld world = RoamingYard();
  auto renderer = MakeRenderer(world);
  for (StereoResolution resolution : {StereoResolution::kSubsampled, StereoResolution::kFull}) {
    HaarCounts counts;
    for (const Pose2& pose : {world.start_pose(), Pose2{3.0, 3.0, 0.0}, Pose2{1.0, 4.0, -0.5}, Pose2{4.5, 2.0, 2.0}}) {
      const StereoRender render = renderer->Render(PoseOnTerrain(world, pose), resolution, 1);
      CountHaar(render.left, &counts);
      CountHaar(render.right, &counts);
    }
    ASSERT_GT(counts.rock_total, 600);
    ASSERT_GT(counts.soil_total, 60000);
    const double rock = static_cast<double>(counts.rock_fired) / counts.rock_total;
    const double soil = static_cast<double>(counts.soil_fired) / counts.soil_total;
    RecordProperty(resolution == StereoResolution::kFull ? "full_rock_soil" : "half_rock_soil",
                   std::to_string(rock) + "/" + std::to_string(soil));
    std::printf("Haar fired fraction %s: rock %.3f soil %.3f\n",
                resolution == StereoResolution::kFull ? "512x486" : "256x243", rock, soil);
    EXPECT_GT(rock, 0.25);
    EXPECT_LT(soil, 0.08);
    EXPECT_GT(rock, 5.0 * soil);
  }
}

}  // namespace
}  // namespace rover

namespace rover {
namespace {

TEST(StereoRendererTest, RebuildRocksDropsARockTheArmTook) {
  proto::World spec = testing::FlatYardSpec();
  proto::Rock* rock = testing::AddRock(&spec, 1.9, 3.0, 0.03, 0.025);
  rock->set_id(11);
  rock->set_sample(true);
  SimWorld world = testing::Build(spec);
  auto renderer = MakeRenderer(world);
  const Eigen::Isometry3d pose = PoseOnTerrain(world, {1.0, 3.0, 0.0});
  const StereoRender before = renderer->Render(pose, StereoResolution::kSubsampled, 1);
  EXPECT_GT(cv::countNonZero(before.left.id == 11), 20);
  // A point 3.5 cm down-sun of the rock (sun from azimuth 140 deg) is in its shadow until it goes.
  const double shade_x = 1.9 + 0.035 * std::cos(DegToRad(140.0 + 180.0));
  const double shade_y = 3.0 + 0.035 * std::sin(DegToRad(140.0 + 180.0));
  EXPECT_LT(renderer->scene().GroundSunFraction(shade_x, shade_y), 0.5);
  ASSERT_TRUE(world.RemoveRock(11));
  renderer->scene().RebuildRocks(world);
  const StereoRender after = renderer->Render(pose, StereoResolution::kSubsampled, 1);
  EXPECT_EQ(cv::countNonZero(after.left.id == 11), 0);
  EXPECT_EQ(cv::countNonZero(after.left.id > 0), 0);  // no rock left, and no shadow of one
  EXPECT_EQ(renderer->scene().GroundSunFraction(shade_x, shade_y), 1.0);
}

}  // namespace
}  // namespace rover
