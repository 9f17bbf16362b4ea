// The field of thesis 3.4.1 pinned numerically: each body's outline is a streamline (zero normal
// velocity, constant stream function), the free stream is recovered far away, and streamlines
// started outside a grown body never enter it.
#include "rover_server/planning/potential_flow.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "common/geometry/pose2.h"
#include "rover_server/planning/obstacle.h"

namespace rover {
namespace {

// Largest |v·n| / U over the outline, n the outline's outward normal, for a fixed α.
double MaxNormalVelocity(const PotentialFlow& flow, const Obstacle& o, double alpha) {
  double worst = 0.0;
  const int n = 360;
  const double a = o.shape == Obstacle::Shape::kCircle ? o.radius_m : o.semi_major_m;
  const double b = o.shape == Obstacle::Shape::kCircle ? o.radius_m : o.semi_minor_m;
  const double c = std::cos(o.orientation_rad), s = std::sin(o.orientation_rad);
  for (int i = 0; i < n; ++i) {
    const double t = 2 * kPi * (i + 0.5) / n;
    const Eigen::Vector2d q(a * std::cos(t), b * std::sin(t));
    const Eigen::Vector2d p = o.center_m + Eigen::Vector2d(c * q.x() - s * q.y(), s * q.x() + c * q.y());
    Eigen::Vector2d nb(b * std::cos(t), a * std::sin(t));
    nb.normalize();
    const Eigen::Vector2d normal(c * nb.x() - s * nb.y(), s * nb.x() + c * nb.y());
    worst = std::max(worst, std::abs(flow.VelocityAt(p, alpha).dot(normal)) / flow.speed());
  }
  return worst;
}

TEST(PotentialFlowTest, CircleBoundaryHasNoNormalVelocity) {
  const Obstacle circle = Obstacle::Circle({2.0, 1.0}, 0.4);
  const PotentialFlow flow({10.0, 1.0}, {circle}, 1.5);
  for (double alpha : {0.0, 0.7, -2.0, 3.0}) {
    EXPECT_LT(MaxNormalVelocity(flow, circle, alpha), 1e-9) << "alpha " << alpha;
  }
  // The front and rear stagnation points of a cylinder, and twice the speed at its shoulders.
  EXPECT_LT(flow.VelocityAt({1.6, 1.0}, 0.0).norm(), 1e-9);
  EXPECT_NEAR(flow.VelocityAt({2.0, 1.4}, 0.0).x(), 3.0, 1e-9);
}

TEST(PotentialFlowTest, RotatedEllipseBoundaryHasNoNormalVelocity) {
  for (double theta : {0.0, 0.5, -1.2, 2.8}) {
    const Obstacle ellipse = Obstacle::Ellipse({-1.0, 3.0}, 0.6, 0.2, theta);
    const PotentialFlow flow({5.0, 5.0}, {ellipse});
    for (double alpha : {0.0, 0.9, -2.5}) {
      EXPECT_LT(MaxNormalVelocity(flow, ellipse, alpha), 1e-9) << "theta " << theta << " alpha " << alpha;
    }
  }
}

TEST(PotentialFlowTest, StreamFunctionIsConstantOnAnEllipse) {
  const Obstacle ellipse = Obstacle::Ellipse({0.5, -0.5}, 0.5, 0.3, 0.4);
  const PotentialFlow flow({5.0, 0.0}, {ellipse});
  double lo = 1e9, hi = -1e9;
  for (const Eigen::Vector2d& p : ellipse.Outline(200)) {
    const double psi = flow.Potential(p, 0.3).imag();
    lo = std::min(lo, psi), hi = std::max(hi, psi);
  }
  EXPECT_LT(hi - lo, 1e-9);
}

TEST(PotentialFlowTest, FreeStreamFarAway) {
  const PotentialFlow flow({0.0, 0.0}, {Obstacle::Circle({0.0, 0.0}, 0.3), Obstacle::Ellipse({1.0, 0.0}, 0.5, 0.1, 1.0)},
                           2.0);
  for (double alpha : {0.0, 1.0, -2.0}) {
    const Eigen::Vector2d v = flow.VelocityAt({300.0, -400.0}, alpha);
    EXPECT_NEAR(v.x(), 2.0 * std::cos(alpha), 1e-4);
    EXPECT_NEAR(v.y(), 2.0 * std::sin(alpha), 1e-4);
  }
}

TEST(PotentialFlowTest, VelocityPointsAtTheGoalWithoutBodies) {
  const PotentialFlow flow({3.0, 4.0}, {});
  const Eigen::Vector2d v = flow.Velocity({0.0, 0.0});
  EXPECT_NEAR(v.x(), 0.6, 1e-12);
  EXPECT_NEAR(v.y(), 0.8, 1e-12);
  EXPECT_EQ(flow.Velocity({3.0, 4.0}).norm(), 0.0);
}

TEST(PotentialFlowTest, StreamlineNeverEntersGrownObstacle) {
  // Random fields of separated bodies: every streamline started outside the grown outlines
  // reaches the goal or stops, never inside a physical outline grown by the margin the flow's
  // bodies carry beyond it.
  std::mt19937 rng(19);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int lines = 0, reached = 0;
  for (int field = 0; field < 40; ++field) {
    std::vector<Obstacle> safety, bodies;
    for (int k = 0; k < 6; ++k) {
      const Eigen::Vector2d c(1.0 + 4.0 * u(rng), 1.0 + 4.0 * u(rng));
      Obstacle o = u(rng) < 0.5 ? Obstacle::Circle(c, 0.2 + 0.3 * u(rng))
                                : Obstacle::Ellipse(c, 0.25 + 0.3 * u(rng), 0.1 + 0.15 * u(rng), 2 * kPi * u(rng));
      const Obstacle body = Grown(o, 0.1);
      bool apart = true;
      for (const Obstacle& b : bodies) apart = apart && !Overlap(Grown(b, 0.2), Grown(body, 0.2));
      if (!apart) continue;
      safety.push_back(o);
      bodies.push_back(body);
    }
    const Eigen::Vector2d goal(6.5, 3.0 + 2.0 * (u(rng) - 0.5));
    const PotentialFlow flow(goal, bodies);
    for (int s = 0; s < 10; ++s) {
      const Eigen::Vector2d start(-0.5, 6.0 * u(rng));
      const auto line = flow.Streamline(start, 0.01, 20.0);
      ++lines;
      if ((line.back() - goal).norm() < 0.02) ++reached;
      for (const Eigen::Vector2d& p : line) {
        for (const Obstacle& o : safety) {
          ASSERT_GT(o.SignedDistance(p), 0.0) << "field " << field << " start " << start.transpose() << " at "
                                             << p.transpose();
        }
      }
    }
  }
  // Most lines get there; the rest stop at a rear stagnation point (the field is not a sink).
  EXPECT_GT(reached, lines * 8 / 10);
}

TEST(ObstacleTest, GrownEllipseHoldsItsParallelCurve) {
  const Obstacle thin = Obstacle::Ellipse({0, 0}, 1.0, 0.05, 0.3);
  const Obstacle grown = Grown(thin, 0.4);
  for (const Eigen::Vector2d& p : thin.Outline(720)) {
    // Points 0.4 m off the outline along its normal, approximated by the distance: probe a ring.
    for (int k = 0; k < 16; ++k) {
      const Eigen::Vector2d q = p + 0.399 * Eigen::Vector2d(std::cos(k * kPi / 8), std::sin(k * kPi / 8));
      if (thin.SignedDistance(q) <= 0.399) {
        EXPECT_TRUE(grown.Contains(q)) << q.transpose();
      }
    }
  }
}

TEST(ObstacleTest, SignedDistanceOfAnEllipse) {
  const Obstacle e = Obstacle::Ellipse({1, 1}, 0.5, 0.2, kPi / 2);
  EXPECT_NEAR(e.SignedDistance({1.0, 2.0}), 0.5, 1e-9);   // along the major axis (turned to y)
  EXPECT_NEAR(e.SignedDistance({1.5, 1.0}), 0.3, 1e-9);   // along the minor axis
  EXPECT_NEAR(e.SignedDistance({1.0, 1.0}), -0.2, 1e-9);  // the centre: the minor axis is nearest
}

}  // namespace
}  // namespace rover
