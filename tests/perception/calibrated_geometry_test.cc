#include "rover_server/perception/calibrated_geometry.h"

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "common/camera/stereo_rig.h"
#include "common/options/options_loader.h"

namespace rover {
namespace {

// Every answer of a geometry that has tabulated its whole pixels' rays, against the same
// geometry without the table: the same doubles (not merely close), at whole pixels inside the
// image and on its edges, at fractional pixels, off the image and for NaN, where the table must
// step aside for the lens model.
TEST(CalibratedGeometryTest, CachedWholePixelRaysChangeNoAnswer) {
  auto rig = ReadStereoRigYaml(DefaultDeployDir() + "/calibration/sim_stereo_256x243.yml");
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  const CalibratedGeometry plain(*rig);
  CalibratedGeometry cached(*rig);
  cached.CacheWholePixelRays();
  const double w = rig->left.width(), h = rig->left.height(), nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> us = {0.0, 1.0, 17.0, 128.0, w - 1.0, w, -1.0, 40.5, 99.25, -0.0, nan};
  const std::vector<double> vs = {0.0, 3.0, 121.0, h - 1.0, h, -2.0, 60.75, nan};
  auto same = [](double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; };
  int compared = 0;
  for (double u : us) {
    for (double v : vs) {
      EpipolarLine a_line, b_line;
      double a_min, a_max, b_min, b_max;
      plain.RightSearchFor(u, v, 0.0, 0.0, &a_line, &a_min, &a_max);
      cached.RightSearchFor(u, v, 0.0, 0.0, &b_line, &b_min, &b_max);
      EXPECT_TRUE(same(a_line.a, b_line.a) && same(a_line.b, b_line.b) && same(a_line.c, b_line.c) &&
                  same(a_min, b_min) && same(a_max, b_max))
          << "search for " << u << ", " << v;
      const EpipolarLine a_back = plain.LeftLineFor(u, v), b_back = cached.LeftLineFor(u, v);
      EXPECT_TRUE(same(a_back.a, b_back.a) && same(a_back.b, b_back.b) && same(a_back.c, b_back.c))
          << "left line for " << u << ", " << v;
      // A match a few columns to the left, on the right image's pixels as the matcher gives them.
      const double u2 = u - 6.0, v2 = v + 1.0;
      Eigen::Vector2d a_on, a_t, b_on, b_t;
      const bool a_ok = plain.RightCurveNear(u, v, u2, v2, &a_on, &a_t);
      ASSERT_EQ(a_ok, cached.RightCurveNear(u, v, u2, v2, &b_on, &b_t)) << u << ", " << v;
      if (a_ok) {
        EXPECT_TRUE(a_on == b_on && a_t == b_t) << "curve near " << u << ", " << v;
      }
      const auto a_point = plain.TriangulateWithCovariance(u, v, u2, v2, 0.0, 0.25);
      const auto b_point = cached.TriangulateWithCovariance(u, v, u2, v2, 0.0, 0.25);
      ASSERT_EQ(a_point.has_value(), b_point.has_value()) << u << ", " << v;
      if (a_point) {
        EXPECT_TRUE(a_point->p_left_m == b_point->p_left_m && a_point->cov_left_m2 == b_point->cov_left_m2 &&
                    a_point->range_sigma_m == b_point->range_sigma_m)
            << "triangulation of " << u << ", " << v;
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 20);  // the in-image pairs triangulate
}

}  // namespace
}  // namespace rover
