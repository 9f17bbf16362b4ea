#include "rover_server/planning/potential_flow.h"

#include <cmath>
#include <utility>

namespace rover {
namespace {

using Complex = std::complex<double>;

Complex ToComplex(const Eigen::Vector2d& p) { return {p.x(), p.y()}; }

// The Joukowski inverse ξ(ζ) of ζ = ξ + c²/ξ outside the slit: of the two roots (whose product
// is c²) the one with |ξ| >= c.
Complex JoukowskiInverse(const Complex& zeta, double c2) {
  const Complex s = std::sqrt(zeta * zeta - 4.0 * c2);
  const Complex xi1 = 0.5 * (zeta + s), xi2 = 0.5 * (zeta - s);
  return std::norm(xi1) >= std::norm(xi2) ? xi1 : xi2;
}

}  // namespace

PotentialFlow::PotentialFlow(const Eigen::Vector2d& goal_m, std::vector<Obstacle> bodies, double speed)
    : goal_m_(goal_m), bodies_(std::move(bodies)), speed_(speed) {
  prepared_.reserve(bodies_.size());
  for (const Obstacle& o : bodies_) {
    Body b;
    b.center = ToComplex(o.center_m);
    if (o.shape == Obstacle::Shape::kCircle) {
      b.rotation = 1.0;
      b.c2 = 0.0;
      b.R2 = o.radius_m * o.radius_m;
    } else {
      b.rotation = std::polar(1.0, -o.orientation_rad);
      b.c2 = 0.25 * (o.semi_major_m * o.semi_major_m - o.semi_minor_m * o.semi_minor_m);
      const double R = 0.5 * (o.semi_major_m + o.semi_minor_m);
      b.R2 = R * R;
    }
    prepared_.push_back(b);
  }
}

Complex PotentialFlow::PerturbationDerivative(const Complex& z, const Complex& stream) const {
  // stream = e^{-iα}; in a body's frame the free stream is e^{-iβ} = e^{-iα} e^{iθ}.
  Complex sum = 0.0;
  for (const Body& b : prepared_) {
    const Complex zeta = (z - b.center) * b.rotation;
    const Complex e_minus_beta = stream * std::conj(b.rotation);
    const Complex e_plus_beta = std::conj(e_minus_beta);
    Complex dw_dzeta;
    if (b.c2 == 0.0) {
      // w = -U R² e^{iβ} / ζ.
      dw_dzeta = speed_ * b.R2 * e_plus_beta / (zeta * zeta);
    } else {
      // w = -U ((ξ - ζ) e^{-iβ} + R² e^{iβ} / ξ), dξ/dζ = 1 / (1 - c²/ξ²).
      const Complex xi = JoukowskiInverse(zeta, b.c2);
      const Complex xi2 = xi * xi;
      const Complex dxi = 1.0 / (1.0 - b.c2 / xi2);
      dw_dzeta = -speed_ * ((dxi - 1.0) * e_minus_beta - b.R2 * e_plus_beta * dxi / xi2);
    }
    sum += dw_dzeta * b.rotation;  // dζ/dz = e^{-iθ}
  }
  return sum;
}

Eigen::Vector2d PotentialFlow::VelocityAt(const Eigen::Vector2d& p_m, double alpha_rad) const {
  const Complex stream = std::polar(1.0, -alpha_rad);
  const Complex dw = -speed_ * stream + PerturbationDerivative(ToComplex(p_m), stream);
  return {-dw.real(), dw.imag()};  // eq. 3.26
}

Eigen::Vector2d PotentialFlow::Velocity(const Eigen::Vector2d& p_m) const {
  const Eigen::Vector2d to_goal = goal_m_ - p_m;
  if (to_goal.squaredNorm() < 1e-18) return Eigen::Vector2d::Zero();
  return VelocityAt(p_m, std::atan2(to_goal.y(), to_goal.x()));
}

std::complex<double> PotentialFlow::Potential(const Eigen::Vector2d& p_m, double alpha_rad) const {
  const Complex z = ToComplex(p_m);
  const Complex stream = std::polar(1.0, -alpha_rad);
  Complex w = -speed_ * z * stream;
  for (const Body& b : prepared_) {
    const Complex zeta = (z - b.center) * b.rotation;
    const Complex e_minus_beta = stream * std::conj(b.rotation);
    const Complex e_plus_beta = std::conj(e_minus_beta);
    const Complex xi = b.c2 == 0.0 ? zeta : JoukowskiInverse(zeta, b.c2);
    w += -speed_ * ((xi - zeta) * e_minus_beta + b.R2 * e_plus_beta / xi);
  }
  return w;
}

int PotentialFlow::BodyContaining(const Eigen::Vector2d& p_m) const {
  for (std::size_t i = 0; i < bodies_.size(); ++i) {
    if (bodies_[i].Contains(p_m)) return static_cast<int>(i);
  }
  return -1;
}

std::vector<Eigen::Vector2d> PotentialFlow::Streamline(const Eigen::Vector2d& start_m, double step_m,
                                                       double max_length_m) const {
  std::vector<Eigen::Vector2d> line{start_m};
  if (!(step_m > 0.0) || !start_m.allFinite()) return line;
  Eigen::Vector2d p = start_m;
  const double stagnant = 1e-6 * speed_;
  for (double length = 0.0; length < max_length_m; length += step_m) {
    if ((goal_m_ - p).norm() <= step_m) {
      line.push_back(goal_m_);
      break;
    }
    const Eigen::Vector2d v1 = Velocity(p);
    if (v1.norm() < stagnant) break;
    const Eigen::Vector2d mid = p + 0.5 * step_m * v1.normalized();
    const Eigen::Vector2d v2 = Velocity(mid);
    if (v2.norm() < stagnant) break;
    p += step_m * v2.normalized();
    if (BodyContaining(p) >= 0) break;
    line.push_back(p);
  }
  return line;
}

}  // namespace rover
