// Sample segmentation's stages (thesis 3.5.1-3.5.4) on drawn images, where each stage's rule can
// be checked by hand, and the whole of it on rendered pairs, where the simulator knows where the
// samples are: centroids in 3-D, closely spaced samples (3.5.6), bad images.
#include "rover_server/segmentation/sample_segmenter.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "common/options/options_loader.h"
#include "rover_server/segmentation/segmentation_options.h"
#include "rover_server/sim/rover_body.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {
namespace {

StereoRig SimCalibration() {
  auto rig = ReadStereoRigYaml(DefaultDeployDir() + "/calibration/sim_stereo_256x243.yml");
  EXPECT_TRUE(rig.ok()) << rig.status().message();
  return *rig;
}

class SegmenterTest : public ::testing::Test {
 protected:
  SegmenterTest() : geometry_(SimCalibration()) { geometry_.CacheWholePixelRays(); }

  SampleSegmenter Make(const proto::SegmentationOptions& o = DefaultSegmentationOptions()) {
    auto s = SampleSegmenter::Create(o, &geometry_);
    EXPECT_TRUE(s.ok()) << s.status().message();
    return std::move(s).value();
  }

  // Fine soil: grey 120 with a little sensor-like noise (it rarely crosses the wavelet threshold).
  cv::Mat Soil(std::uint32_t seed = 1) const {
    cv::Mat image(geometry_.rig().left.height(), geometry_.rig().left.width(), CV_8UC1);
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, 1.5);
    for (int v = 0; v < image.rows; ++v) {
      for (int u = 0; u < image.cols; ++u) image.at<unsigned char>(v, u) = cv::saturate_cast<unsigned char>(120 + noise(rng));
    }
    return image;
  }

  // A coarse-grained stone: a disc of strong noise around grey 170.
  static void DrawStone(cv::Mat* image, cv::Point centre, int radius, std::uint32_t seed = 7) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> grain(0.0, 30.0);
    for (int v = centre.y - radius; v <= centre.y + radius; ++v) {
      for (int u = centre.x - radius; u <= centre.x + radius; ++u) {
        if ((u - centre.x) * (u - centre.x) + (v - centre.y) * (v - centre.y) > radius * radius) continue;
        image->at<unsigned char>(v, u) = cv::saturate_cast<unsigned char>(170 + grain(rng));
      }
    }
  }

  CalibratedGeometry geometry_;
};

TEST_F(SegmenterTest, WorkspaceBetweenTheWheelsLiesLowInTheLeftImage) {
  SampleSegmenter s = Make();
  const cv::Rect ws = s.workspace();
  const int w = geometry_.rig().left.width(), h = geometry_.rig().left.height();
  // The ground 0.38-0.62 m ahead, 0.36 m under a camera pitched 20 deg down: the image's lower part.
  EXPECT_GT(ws.y, h / 3);
  EXPECT_LE(ws.y + ws.height, h);
  EXPECT_GT(ws.width, w / 4);
  // Its centre projects from the middle of the rover-frame rectangle.
  const Eigen::Vector3d p_cam = geometry_.rig().T_rover_leftcam.inverse() * Eigen::Vector3d(0.5, 0.0, 0.0);
  const Eigen::Vector2d px = geometry_.rig().left.Project(p_cam);
  EXPECT_TRUE(ws.contains(cv::Point(static_cast<int>(px.x()), static_cast<int>(px.y()))));
}

TEST_F(SegmenterTest, TexturePointsLieOnTheGridOnlyAroundTheStone) {
  SampleSegmenter s = Make();
  cv::Mat image = Soil();
  const cv::Rect ws = s.workspace();
  const cv::Point centre(ws.x + ws.width / 2, ws.y + ws.height / 2);
  DrawStone(&image, centre, 7);
  Segmentation seg;
  ASSERT_TRUE(s.SegmentLeft(image, &seg).ok());
  ASSERT_GT(seg.texture_points, 0);
  for (int v = 0; v < image.rows; ++v) {
    for (int u = 0; u < image.cols; ++u) {
      if (!seg.stages.texture_points.at<unsigned char>(v, u)) continue;
      // On the 2-pixel grid of the workspace...
      EXPECT_EQ((u - ws.x) % 2, 0);
      EXPECT_EQ((v - ws.y) % 2, 0);
      // ... within the signature's 16-pixel windows of the stone.
      EXPECT_LE(std::hypot(u - centre.x, v - centre.y), 7 + 12) << u << "," << v;
    }
  }
}

TEST_F(SegmenterTest, EdgesAreAdjacentDifferencesThresholdedAtTheGroundsEdginess) {
  proto::SegmentationOptions o = DefaultSegmentationOptions();
  SampleSegmenter s = Make(o);
  cv::Mat image = Soil();
  const cv::Rect ws = s.workspace();
  DrawStone(&image, {ws.x + ws.width / 2, ws.y + ws.height / 2}, 7);
  Segmentation seg;
  ASSERT_TRUE(s.SegmentLeft(image, &seg).ok());
  // The edginess is the raw edges' mean over the adaptation patches.
  double sum = 0.0, area = 0.0;
  for (int i = 0; i < o.adaptation_fractions_size(); i += 4) {
    const int x0 = static_cast<int>(std::lround(o.adaptation_fractions(i) * image.cols));
    const int y0 = static_cast<int>(std::lround(o.adaptation_fractions(i + 1) * image.rows));
    const int x1 = static_cast<int>(std::lround(o.adaptation_fractions(i + 2) * image.cols));
    const int y1 = std::min(image.rows - 1, static_cast<int>(std::lround(o.adaptation_fractions(i + 3) * image.rows)));
    for (int v = y0; v < y1; ++v) {
      for (int u = x0; u < x1; ++u) {
        sum += std::abs(image.at<unsigned char>(v, u + 1) - image.at<unsigned char>(v, u)) +
               std::abs(image.at<unsigned char>(v + 1, u) - image.at<unsigned char>(v, u));
        ++area;
      }
    }
  }
  ASSERT_NEAR(seg.ground_edginess, sum / area, 1e-9);
  int checked = 0;
  for (int v = ws.y; v < ws.y + ws.height; v += 3) {
    for (int u = ws.x; u < ws.x + ws.width; u += 3) {
      const int raw = std::abs(image.at<unsigned char>(v, u + 1) - image.at<unsigned char>(v, u)) +
                      std::abs(image.at<unsigned char>(v + 1, u) - image.at<unsigned char>(v, u));
      ASSERT_EQ(seg.stages.raw_edges.at<std::uint16_t>(v, u), raw);
      EXPECT_EQ(seg.stages.binary_edges.at<unsigned char>(v, u) != 0, raw > o.edge_binary_factor() * seg.ground_edginess);
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

TEST_F(SegmenterTest, KeptPointsAreTexturePointsWhoseEdgeWindowPasses) {
  proto::SegmentationOptions o = DefaultSegmentationOptions();
  SampleSegmenter s = Make(o);
  cv::Mat image = Soil();
  const cv::Rect ws = s.workspace();
  DrawStone(&image, {ws.x + ws.width / 2, ws.y + ws.height / 2}, 7);
  Segmentation seg;
  ASSERT_TRUE(s.SegmentLeft(image, &seg).ok());
  ASSERT_GT(seg.kept_points, 0);
  ASSERT_LT(seg.kept_points, seg.texture_points);  // the window rule drops the outskirts
  const int half = static_cast<int>(o.edge_window_px()) / 2;
  for (int v = ws.y; v < ws.y + ws.height; v += 2) {
    for (int u = ws.x; u < ws.x + ws.width; u += 2) {
      if (!seg.stages.texture_points.at<unsigned char>(v, u)) {
        EXPECT_FALSE(seg.stages.kept_points.at<unsigned char>(v, u));
        continue;
      }
      const cv::Rect window = cv::Rect(u - half, v - half, 2 * half, 2 * half) & cv::Rect(0, 0, image.cols, image.rows);
      const double mean = cv::mean(seg.stages.raw_edges(window))[0];
      EXPECT_EQ(seg.stages.kept_points.at<unsigned char>(v, u) != 0, mean > o.edge_keep_factor() * seg.ground_edginess)
          << u << "," << v << " mean " << mean;
    }
  }
}

TEST_F(SegmenterTest, GapsBetweenPointsAStepApartAreFilledIntoOneBlobPerStone) {
  SampleSegmenter s = Make();
  cv::Mat image = Soil();
  const cv::Rect ws = s.workspace();
  const cv::Point a(ws.x + ws.width / 4, ws.y + ws.height / 2), b(ws.x + 3 * ws.width / 4, ws.y + ws.height / 2);
  DrawStone(&image, a, 6, 3);
  DrawStone(&image, b, 6, 4);
  Segmentation seg;
  ASSERT_TRUE(s.SegmentLeft(image, &seg).ok());
  ASSERT_EQ(seg.blobs.size(), 2u);
  for (const SegmentedBlob& blob : seg.blobs) {
    // Filled: the blob's pixels outnumber its grid points (a solid region, not a lattice).
    EXPECT_GT(blob.area_px, 3 * blob.kept_points);
    const cv::Point near = std::abs(blob.centroid_px.x() - a.x) < std::abs(blob.centroid_px.x() - b.x) ? a : b;
    // Within the half coefficient the signature's even windows sit off their centre.
    EXPECT_NEAR(blob.centroid_px.x(), near.x, 3.0);
    EXPECT_NEAR(blob.centroid_px.y(), near.y, 3.0);
    // The label image carries the blob's number over its pixels, and the count matches.
    EXPECT_EQ(cv::countNonZero(seg.stages.labels == blob.number), blob.area_px);
  }
}

TEST_F(SegmenterTest, PlainSoilGivesNoBlob) {
  SampleSegmenter s = Make();
  Segmentation seg;
  ASSERT_TRUE(s.SegmentLeft(Soil(5), &seg).ok());
  EXPECT_TRUE(seg.blobs.empty());
}

TEST_F(SegmenterTest, BlackSaturatedAndUniformImagesAreErrorsNotSamples) {
  SampleSegmenter s = Make();
  Segmentation seg;
  const cv::Size size(geometry_.rig().left.width(), geometry_.rig().left.height());
  const cv::Mat black(size, CV_8UC1, cv::Scalar(0)), white(size, CV_8UC1, cv::Scalar(255)),
      grey(size, CV_8UC1, cv::Scalar(128));
  Status b = s.Segment(black, black, &seg);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.message().find("black"), std::string::npos) << b.message();
  Status w = s.Segment(white, white, &seg);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.message().find("saturated"), std::string::npos) << w.message();
  Status g = s.Segment(grey, grey, &seg);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.message().find("no texture"), std::string::npos) << g.message();
  Status small = s.Segment(cv::Mat(10, 10, CV_8UC1, cv::Scalar(9)), grey, &seg);
  EXPECT_FALSE(small.ok());
  EXPECT_TRUE(seg.blobs.empty());
}

TEST_F(SegmenterTest, AWorkspaceOutOfViewIsAnErrorAtCreation) {
  StereoRig looking_up = geometry_.rig();
  // Turned to face the sky: the ground ahead is behind the image plane.
  looking_up.T_rover_leftcam.linear() =
      looking_up.T_rover_leftcam.linear() * Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  CalibratedGeometry geometry(looking_up);
  auto s = SampleSegmenter::Create(DefaultSegmentationOptions(), &geometry);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("not in the left camera's view"), std::string::npos) << s.status().message();
}

TEST(SegmentationOptionsTest, DefaultsAreValidAndBadValuesAreRefused) {
  proto::SegmentationOptions o = DefaultSegmentationOptions();
  ASSERT_TRUE(ValidateSegmentationOptions(o).ok());
  EXPECT_EQ(o.step_px(), 2u);         // thesis 3.5.1
  EXPECT_EQ(o.edge_window_px(), 20u);  // thesis 3.5.2
  o.set_workspace_x_max_m(o.workspace_x_min_m());
  EXPECT_FALSE(ValidateSegmentationOptions(o).ok());
  o = DefaultSegmentationOptions();
  o.add_adaptation_fractions(0.5);
  EXPECT_FALSE(ValidateSegmentationOptions(o).ok());
  o = DefaultSegmentationOptions();
  o.set_texture_threshold(std::nan(""));
  EXPECT_FALSE(ValidateSegmentationOptions(o).ok());
}

// Rendered pairs: a level yard with only the stones a test puts 0.5 m ahead of the rover.
class RenderedSegmenterTest : public SegmenterTest {
 protected:
  struct Scene {
    StereoRender render;
    std::unique_ptr<SimWorld> world;
    Eigen::Isometry3d T_world_rover;
  };
  static proto::Rock* AddSample(proto::World* w, double x, double y, double diameter_m, std::uint32_t id) {
    proto::Rock* r = w->add_rocks();
    r->set_id(id);
    r->set_x_m(x);
    r->set_y_m(y);
    r->set_radius_x_m(diameter_m / 2);
    r->set_radius_y_m(0.85 * diameter_m / 2);
    r->set_radius_z_m(0.7 * diameter_m / 2);
    r->set_embed_m(0.2 * 0.7 * diameter_m / 2);
    r->set_sample(true);
    return r;
  }
  static proto::World Yard() {
    proto::World w;
    w.set_name("segmentation_test_yard");
    w.set_size_x_m(4.0);
    w.set_size_y_m(4.0);
    w.mutable_sun()->set_azimuth_deg(140.0);
    w.mutable_sun()->set_elevation_deg(50.0);
    w.set_start_x_m(1.0);
    w.set_start_y_m(2.0);
    return w;
  }
  Scene Render(const proto::World& spec) const {
    Scene scene;
    auto world = SimWorld::FromProto(spec);
    EXPECT_TRUE(world.ok()) << world.status().message();
    scene.world = std::make_unique<SimWorld>(std::move(world).value());
    auto renderer = StereoRenderer::Create(*scene.world, DefaultSimStereoOptions());
    EXPECT_TRUE(renderer.ok());
    scene.T_world_rover = PoseOnTerrain(*scene.world, Pose2{1.0, 2.0, 0.0});
    (*renderer)->Render(scene.T_world_rover, StereoResolution::kSubsampled, 3, &scene.render);
    return scene;
  }
  // The mean of the rock's seen surface points, in the rover frame.
  static Eigen::Vector3d SeenCentroid(const Scene& scene, std::uint32_t id) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (int v = 0; v < scene.render.left.id.rows; ++v) {
      for (int u = 0; u < scene.render.left.id.cols; ++u) {
        if (scene.render.left.id.at<int>(v, u) != static_cast<int>(id)) continue;
        const cv::Vec3f p = scene.render.left.points_cam_m.at<cv::Vec3f>(v, u);
        sum += Eigen::Vector3d(p[0], p[1], p[2]);
        ++n;
      }
    }
    EXPECT_GT(n, 0);
    return scene.T_world_rover.inverse() * scene.render.left.T_world_cam * (sum / std::max(n, 1));
  }
};

TEST_F(RenderedSegmenterTest, ASampleInTheWorkspaceIsLocatedWithinTwoCentimetres) {
  proto::World spec = Yard();
  AddSample(&spec, 1.50, 2.03, 0.04, 11);
  const Scene scene = Render(spec);
  SampleSegmenter s = Make();
  Segmentation seg;
  ASSERT_TRUE(s.Segment(scene.render.left.image, scene.render.right.image, &seg).ok());
  ASSERT_EQ(seg.sample_count(), 1) << (seg.blobs.empty() ? "no blob" : seg.blobs[0].reason);
  const SegmentedBlob& b = seg.blobs[0];
  const Eigen::Vector3d truth = SeenCentroid(scene, 11);
  EXPECT_LT((b.p_rover_m - truth).norm(), 0.02) << b.p_rover_m.transpose() << " vs " << truth.transpose();
  EXPECT_GT(b.diameter_m, 0.02);
  EXPECT_LT(b.diameter_m, 0.08);
  EXPECT_GT(b.volume_m3, 0.0);
}

TEST_F(RenderedSegmenterTest, ALargeRockIsNotOfferedAsASample) {
  proto::World spec = Yard();
  proto::Rock* big = AddSample(&spec, 1.52, 2.0, 0.16, 12);
  big->set_sample(false);
  const Scene scene = Render(spec);
  SampleSegmenter s = Make();
  Segmentation seg;
  ASSERT_TRUE(s.Segment(scene.render.left.image, scene.render.right.image, &seg).ok());
  EXPECT_EQ(seg.sample_count(), 0);
  ASSERT_FALSE(seg.blobs.empty());  // it is seen, and said why it is not a sample
  bool too_large = false;
  for (const SegmentedBlob& b : seg.blobs) too_large |= b.verdict == BlobVerdict::kTooLarge;
  EXPECT_TRUE(too_large);
}

TEST_F(RenderedSegmenterTest, CloseSamplesComeOutAsSeparateBlobs) {
  proto::World spec = Yard();
  AddSample(&spec, 1.50, 2.09, 0.03, 21);
  AddSample(&spec, 1.50, 1.97, 0.03, 22);
  const Scene scene = Render(spec);
  SampleSegmenter s = Make();
  Segmentation seg;
  ASSERT_TRUE(s.Segment(scene.render.left.image, scene.render.right.image, &seg).ok());
  EXPECT_EQ(seg.sample_count(), 2);
}

TEST_F(RenderedSegmenterTest, AnImageWithoutItsRightMatchLocatesNothing) {
  proto::World spec = Yard();
  AddSample(&spec, 1.50, 2.03, 0.04, 11);
  const Scene scene = Render(spec);
  SampleSegmenter s = Make();
  Segmentation seg;
  // The right camera sees plain soil (another yard): the stone's centroid has no match there.
  const Scene empty = Render(Yard());
  ASSERT_TRUE(s.Segment(scene.render.left.image, empty.render.right.image, &seg).ok());
  ASSERT_FALSE(seg.blobs.empty());
  EXPECT_EQ(seg.sample_count(), 0);
  for (const SegmentedBlob& b : seg.blobs) {
    EXPECT_EQ(b.verdict, BlobVerdict::kNotLocated);
    EXPECT_NE(b.reason.find("not located"), std::string::npos);
  }
}

}  // namespace
}  // namespace rover
