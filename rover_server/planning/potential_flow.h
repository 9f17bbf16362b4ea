#pragma once

#include <complex>
#include <vector>

#include <Eigen/Core>

#include "rover_server/planning/obstacle.h"

namespace rover {

// The potential-flow field of thesis 3.4.1 (after Feder and Slotine, its ref. [7]). The workspace
// is the complex plane z = x + iy (world frame, metres); the complex potential is a uniform flow
// of speed U toward the goal,
//     w0 = -U z e^{-iα}                                                    (eq. 3.20, 3.25)
// plus, for each body, the perturbation that makes its outline a streamline:
//   circle of radius r at z0 (the circle theorem; the printed 3.21 puts e^{iα} on z, which would
//   turn the free stream the wrong way: the e^{-iα} belongs to z, the e^{+iα} to the doublet):
//     w = -U ((z - z0) e^{-iα} + r² e^{iα} / (z - z0))
//   ellipse of semi-axes a >= b at z0 turned by θ: in its own frame ζ = (z - z0) e^{-iθ}, the
//   free stream comes at β = α - θ, and the Joukowski map ζ = ξ + c²/ξ, c² = (a² - b²)/4
//   (eq. 3.22 with r² = a² - b²) takes the circle |ξ| = R = (a + b)/2 onto the ellipse, so
//     w = -U (ξ e^{-iβ} + R² e^{iβ} / ξ),   ξ = (ζ ± sqrt(ζ² - 4c²)) / 2   (eq. 3.23, 3.24)
//   with the root outside the circle |ξ| = c (|ξ| >= c). Far away ξ -> ζ and w -> the free stream.
// The bodies are superposed (each contributes w_body - w0), which is exact for one body and
// approximate for several; the planner grows the bodies by a margin to cover the difference.
// Velocity follows eq. 3.26: u = -Re(dw/dz), v = Im(dw/dz).
class PotentialFlow {
 public:
  // `bodies` as the flow sees them (the planner passes grown outlines); U = speed, > 0.
  PotentialFlow(const Eigen::Vector2d& goal_m, std::vector<Obstacle> bodies, double speed = 1.0);
  PotentialFlow() : PotentialFlow(Eigen::Vector2d::Zero(), {}) {}

  // The flow velocity at p_m (same units as U), the free stream aimed at the goal from p_m itself
  // (eq. 3.25: α is re-taken from the rover's position at every step). Zero at the goal. Inside a
  // body the value is the analytic continuation, meaningless for steering.
  Eigen::Vector2d Velocity(const Eigen::Vector2d& p_m) const;
  // The velocity with one fixed free-stream angle α (rad, from the world x axis, CCW+).
  Eigen::Vector2d VelocityAt(const Eigen::Vector2d& p_m, double alpha_rad) const;
  // The complex potential w = φ + iψ at p_m for a fixed α: the stream function ψ = Im w is
  // constant along each body's outline when that body is alone.
  std::complex<double> Potential(const Eigen::Vector2d& p_m, double alpha_rad) const;

  // A streamline of Velocity() from start_m, by midpoint steps of step_m along the unit
  // direction, until max_length_m, the goal (within step_m), a stagnation point (|v| < 1e-6 U)
  // or a body's inside. start_m first.
  std::vector<Eigen::Vector2d> Streamline(const Eigen::Vector2d& start_m, double step_m,
                                          double max_length_m) const;

  const Eigen::Vector2d& goal_m() const { return goal_m_; }
  const std::vector<Obstacle>& bodies() const { return bodies_; }
  double speed() const { return speed_; }
  // Index of the first body containing p_m, or -1.
  int BodyContaining(const Eigen::Vector2d& p_m) const;

 private:
  // Per body, what each query needs.
  struct Body {
    std::complex<double> center;
    std::complex<double> rotation;  // e^{-iθ}: world -> body frame
    double c2 = 0.0;                // (a² - b²)/4; 0 for circles
    double R2 = 0.0;                // ((a + b)/2)²
  };
  // d(w_body - w0)/dz summed over the bodies, for e^{-iα} = `stream`.
  std::complex<double> PerturbationDerivative(const std::complex<double>& z, const std::complex<double>& stream) const;

  Eigen::Vector2d goal_m_;
  std::vector<Obstacle> bodies_;
  std::vector<Body> prepared_;
  double speed_;
};

}  // namespace rover
