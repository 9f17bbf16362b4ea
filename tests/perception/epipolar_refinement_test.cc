#include "rover_server/perception/epipolar_refinement.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "common/camera/stereo_rig.h"
#include "common/options/options_loader.h"
#include "rover_server/perception/calibrated_geometry.h"
#include "rover_server/perception/ncc_matcher.h"
#include "rover_server/perception/terrain_mapper.h"

namespace rover {
namespace {

// A smooth texture of a few sinusoids, evaluated at x + shift (so the right image of a pair at
// disparity d is Texture(d)): subpixel shifts without interpolation artefacts.
double TextureAt(double x, double y) {
  return 128.0 + 40.0 * std::sin(0.71 * x + 0.31 * y) + 30.0 * std::sin(0.23 * x - 0.52 * y) +
         20.0 * std::sin(1.13 * x + 0.87 * y + 1.0);
}

cv::Mat Texture(double shift, int w = 96, int h = 64) {
  cv::Mat image(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) image.at<unsigned char>(y, x) = cv::saturate_cast<unsigned char>(TextureAt(x + shift, y));
  return image;
}

TEST(EpipolarRefinementTest, FindsTheSubpixelShiftMoreExactlyThanTheParabola) {
  const double d = 6.37;
  const cv::Mat left = Texture(0.0), right = Texture(d);
  const RectifiedGeometry geometry;
  const NccMatcher matcher(left, right, 7);
  double parabola_error = 0.0, refined_error = 0.0;
  int n = 0;
  for (int v = 20; v <= 44; v += 4) {
    for (int u = 30; u <= 70; u += 4) {
      SearchBand band;
      band.line = geometry.RightLineFor(u, v);
      band.u_min = u - 20;
      band.u_max = u;
      band.max_row_offset = 0;
      const NccMatch m = matcher.Match(NccMatcher::kLeft, u, v, band, true);
      ASSERT_TRUE(m.found);
      ASSERT_EQ(m.u, u - 6);
      EpipolarRefineResult r;
      ASSERT_TRUE(RefineAlongEpipolar(left, right, u, v, 3, geometry, m.u_sub, m.v_sub, {}, &r));
      EXPECT_EQ(r.v2, v);  // on the line
      parabola_error += std::abs(m.u_sub - (u - d));
      refined_error += std::abs(r.u2 - (u - d));
      EXPECT_GT(r.score, 0.99f);
      ++n;
    }
  }
  parabola_error /= n;
  refined_error /= n;
  EXPECT_LT(refined_error, 0.03);
  EXPECT_LT(refined_error, parabola_error / 2);
}

TEST(EpipolarRefinementTest, BringsAMatchThatSlidAlongAnEdgeBackOntoTheLine) {
  // A diagonal ramp: every position along the 45-degree isophotes scores alike, so a band search
  // may take the match a row off the line and a column off with it. Constrained to the line, the
  // shift is the disparity.
  cv::Mat left(64, 96, CV_8UC1), right(64, 96, CV_8UC1);
  const double d = 5.0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) {
      left.at<unsigned char>(y, x) = cv::saturate_cast<unsigned char>(128 + 60 * std::tanh((x + y - 80) / 3.0));
      right.at<unsigned char>(y, x) = cv::saturate_cast<unsigned char>(128 + 60 * std::tanh((x + d + y - 80) / 3.0));
    }
  const RectifiedGeometry geometry;
  const int u = 48, v = 32;  // on the edge
  EpipolarRefineResult r;
  ASSERT_TRUE(RefineAlongEpipolar(left, right, u, v, 3, geometry, u - d + 1.0, v - 1.0, {}, &r));
  EXPECT_NEAR(r.u2, u - d, 0.02);
  EXPECT_EQ(r.v2, v);
  EXPECT_NEAR(r.start_off_curve_px, 1.0, 1e-9);
}

TEST(EpipolarRefinementTest, RejectsTextureThatDoesNotFixTheShift) {
  const RectifiedGeometry geometry;
  EpipolarRefineResult r;
  // Flat.
  const cv::Mat flat(64, 96, CV_8UC1, cv::Scalar(100));
  EXPECT_FALSE(RefineAlongEpipolar(flat, flat, 48, 32, 3, geometry, 43.0, 32.0, {}, &r));
  // An edge along the line: nothing changes along it.
  cv::Mat rim(64, 96, CV_8UC1, cv::Scalar(40));
  rim.rowRange(32, 64).setTo(200);
  EXPECT_FALSE(RefineAlongEpipolar(rim, rim, 48, 32, 3, geometry, 43.0, 32.0, {}, &r));
  // A window leaving the image.
  const cv::Mat texture = Texture(0.0);
  EXPECT_FALSE(RefineAlongEpipolar(texture, texture, 2, 32, 3, geometry, 1.0, 32.0, {}, &r));
  // A start beyond the allowed shift from the peak.
  EpipolarRefineOptions tight;
  tight.max_shift_px = 0.2;
  EXPECT_TRUE(RefineAlongEpipolar(texture, Texture(3.0), 48, 32, 3, geometry, 45.0, 32.0, tight, &r));
  EXPECT_FALSE(RefineAlongEpipolar(texture, Texture(3.0), 48, 32, 3, geometry, 45.7, 32.0, tight, &r));
}

TEST(EpipolarRefinementTest, MeasuresHowMuchTextureVariesAlongTheLine) {
  // An edge 10 degrees off a horizontal line: refinable, but only sin^2(10 deg) = 0.03 of its
  // gradient lies along the line (epipolar_refine_min_texture_along rejects it); a texture
  // without a direction has about half.
  cv::Mat left(64, 96, CV_8UC1), right(64, 96, CV_8UC1);
  const double slope = std::tan(10.0 * M_PI / 180.0), d = 5.0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) {
      auto f = [&](double xx) { return 128.0 + 60.0 * std::tanh((y - 32 - slope * (xx - 48)) / 1.5); };
      left.at<unsigned char>(y, x) = cv::saturate_cast<unsigned char>(f(x));
      right.at<unsigned char>(y, x) = cv::saturate_cast<unsigned char>(f(x + d));
    }
  const RectifiedGeometry geometry;
  EpipolarRefineResult r;
  EpipolarRefineOptions wide;
  wide.max_shift_px = 3.0;
  ASSERT_TRUE(RefineAlongEpipolar(left, right, 48, 32, 3, geometry, 48 - d, 32, wide, &r));
  EXPECT_NEAR(r.texture_along, std::pow(std::sin(10.0 * M_PI / 180.0), 2), 0.02);
  ASSERT_TRUE(RefineAlongEpipolar(Texture(0.0), Texture(6.0), 48, 32, 3, geometry, 42.0, 32.0, {}, &r));
  EXPECT_GT(r.texture_along, 0.3);
  // Through the options: the edge is refused at 0.05, kept at 0.
  proto::TerrainMapOptions o = RectifiedPairOptions();
  o.set_epipolar_refine_iterations(8);
  o.set_epipolar_refine_max_shift_px(3.0);
  float u2 = 48 - d, v2 = 32;
  EXPECT_TRUE(RefineMatchForOptions(o, left, right, 48, 32, geometry, &u2, &v2));
  o.set_epipolar_refine_min_texture_along(0.05);
  u2 = 48 - d;
  v2 = 32;
  EXPECT_FALSE(RefineMatchForOptions(o, left, right, 48, 32, geometry, &u2, &v2));
}

TEST(EpipolarRefinementTest, ShearMeasuresASlantedWindowAtItsCentreRow) {
  // Disparity growing by 0.25 px a row (the ground seen from a rover): a fronto-parallel window
  // averages the rows' shifts with their texture's weights, the sheared fit measures the centre.
  cv::Mat left(64, 96, CV_8UC1), right(64, 96, CV_8UC1);
  const double d0 = 6.0, slope = 0.25;
  const int v = 32;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) {
      // Texture that varies in strength from row to row, so the window's rows weigh unequally.
      const double strength = 0.3 + 0.7 * (y % 7) / 6.0;
      auto f = [&](double xx) { return 128.0 + 80.0 * strength * std::sin(0.6 * xx) + 20.0 * std::sin(0.37 * xx + 0.5 * y); };
      left.at<unsigned char>(y, x) = cv::saturate_cast<unsigned char>(f(x));
      right.at<unsigned char>(y, x) = cv::saturate_cast<unsigned char>(f(x + d0 + slope * (y - v)));
    }
  const RectifiedGeometry geometry;
  EpipolarRefineOptions plain, sheared;
  sheared.shear = true;
  double plain_error = 0.0, shear_error = 0.0;
  for (int u = 30; u <= 70; u += 5) {
    EpipolarRefineResult a, b;
    ASSERT_TRUE(RefineAlongEpipolar(left, right, u, v, 3, geometry, u - d0, v, plain, &a));
    ASSERT_TRUE(RefineAlongEpipolar(left, right, u, v, 3, geometry, u - d0, v, sheared, &b));
    plain_error += std::abs(a.u2 - (u - d0));
    shear_error += std::abs(b.u2 - (u - d0));
    EXPECT_NEAR(b.shear, slope, 0.05);  // towards larger disparity going down
  }
  EXPECT_LT(shear_error, plain_error);
  EXPECT_LT(shear_error / 9, 0.05);
}

TEST(EpipolarRefinementTest, CalibratedCurveNearAMatchIsTheLensCurve) {
  auto rig = ReadStereoRigYaml(DefaultDeployDir() + "/calibration/sim_stereo_256x243.yml");
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  const CalibratedGeometry geometry(*rig);
  // The calibration's camera mount, for the terrain prior (max_below_wheel_plane_m); a rig
  // without one has none.
  Eigen::Isometry3d mount;
  ASSERT_TRUE(geometry.LeftCameraMount(&mount));
  EXPECT_TRUE(mount.isApprox(rig->T_rover_leftcam));
  StereoRig unmounted = *rig;
  unmounted.T_rover_leftcam = Eigen::Isometry3d::Identity();
  EXPECT_FALSE(CalibratedGeometry(unmounted).LeftCameraMount(&mount));
  // A point seen by both cameras near the image's corner, where the curve bends most.
  for (const Eigen::Vector2d& pixel : {Eigen::Vector2d(30, 200), Eigen::Vector2d(128, 150), Eigen::Vector2d(220, 100)}) {
    const Eigen::Vector3d ray = rig->left.Unproject(pixel);
    const Eigen::Vector3d p_left = ray * 1.2;
    const Eigen::Vector2d right = rig->right.Project(rig->R_right_left * p_left + rig->T_right_left_m);
    Eigen::Vector2d on, t;
    ASSERT_TRUE(geometry.RightCurveNear(pixel.x(), pixel.y(), right.x(), right.y(), &on, &t));
    EXPECT_NEAR((on - right).norm(), 0.0, 1e-3);
    EXPECT_NEAR(t.norm(), 1.0, 1e-9);
    EXPECT_LT(t.x(), 0.0);  // nearer depths move the match left
    // Off the curve, across it: back to the same point.
    const Eigen::Vector2d normal(-t.y(), t.x());
    ASSERT_TRUE(geometry.RightCurveNear(pixel.x(), pixel.y(), right.x() + 1.5 * normal.x(), right.y() + 1.5 * normal.y(),
                                        &on, &t));
    EXPECT_NEAR((on - right).norm(), 0.0, 0.01);
  }
}

TEST(TerrainMapperTest, EpipolarRefinementMakesSubpixelDisparitiesExact) {
  const double d = 5.4;
  const cv::Mat left = Texture(0.0, 256, 243), right = Texture(d, 256, 243);
  proto::TerrainMapOptions thesis = RectifiedPairOptions();
  thesis.set_final_step_px(4);
  proto::TerrainMapOptions refined = thesis;
  refined.set_epipolar_refine_iterations(10);
  refined.set_epipolar_refine_max_shift_px(1.5);
  auto a = TerrainMapper::Create(thesis)->Compute(left, right, RectifiedGeometry(), {});
  auto b = TerrainMapper::Create(refined)->Compute(left, right, RectifiedGeometry(), {});
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_GT(a->points.size(), 50u);
  auto mean_error = [&](const TerrainMap& map) {
    double sum = 0.0;
    for (const TerrainPoint& p : map.points) sum += std::abs(p.disparity() - d);
    return sum / static_cast<double>(map.points.size());
  };
  EXPECT_GT(b->points.size(), a->points.size() * 9 / 10);
  EXPECT_LT(mean_error(*b), 0.03);
  EXPECT_LT(mean_error(*b), mean_error(*a) / 2);
  std::printf("mean disparity error: parabola %.3f px, refined %.3f px\n", mean_error(*a), mean_error(*b));
}

}  // namespace
}  // namespace rover
