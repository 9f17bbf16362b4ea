#include "rover_server/perception/epipolar_refinement.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace rover {

namespace {

constexpr int kMaxWindow = 11;

// Bilinear sample of an 8-bit image at (x, y); the caller keeps (x, y) inside [0, cols - 1) x
// [0, rows - 1).
inline float Bilinear(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const unsigned char* r0 = image.ptr<unsigned char>(y0) + x0;
  const unsigned char* r1 = r0 + image.step;
  const float top = r0[0] + fx * (r0[1] - r0[0]);
  const float bottom = r1[0] + fx * (r1[1] - r1[0]);
  return top + fy * (bottom - top);
}

}  // namespace

bool RefineAlongEpipolar(const cv::Mat& left, const cv::Mat& right, int u1, int v1, int half,
                         const StereoGeometry& geometry, double u2, double v2, const EpipolarRefineOptions& options,
                         EpipolarRefineResult* out) {
  if (half < 1 || 2 * half + 1 > kMaxWindow) return false;
  if (u1 < half || v1 < half || u1 + half >= left.cols || v1 + half >= left.rows) return false;
  Eigen::Vector2d c0, t;
  if (!geometry.RightCurveNear(u1, v1, u2, v2, &c0, &t)) return false;
  const int w = 2 * half + 1, n = w * w;
  float l[kMaxWindow * kMaxWindow];
  double l_mean = 0.0;
  for (int y = -half, k = 0; y <= half; ++y) {
    const unsigned char* row = left.ptr<unsigned char>(v1 + y) + u1;
    for (int x = -half; x <= half; ++x, ++k) {
      l[k] = row[x];
      l_mean += row[x];
    }
  }
  l_mean /= n;
  // Room for the window, the half-pixel gradient taps and the largest shift and shear allowed.
  // Every tap of the window, shifted by `along` px along the curve at most, inside the image.
  auto inside = [&](double along) {
    const double margin = half + 1.0 + along;
    return c0.x() - margin >= 0.0 && c0.y() - margin >= 0.0 && c0.x() + margin < right.cols - 1 &&
           c0.y() + margin < right.rows - 1;
  };
  if (!inside(0.0)) return false;

  const int params = options.shear ? 4 : 3;  // shift, [shear,] gain, offset
  double s = 0.0, shear = 0.0, gain = 1.0, offset = 0.0;
  {
    // Gain and offset from the windows' moments at the start.
    double r_sum = 0.0, r_sq = 0.0, l_sq = 0.0;
    for (int y = -half, k = 0; y <= half; ++y) {
      for (int x = -half; x <= half; ++x, ++k) {
        const float r = Bilinear(right, c0.x() + x, c0.y() + y);
        r_sum += r;
        r_sq += r * r;
        l_sq += (l[k] - l_mean) * (l[k] - l_mean);
      }
    }
    const double r_mean = r_sum / n, r_var = r_sq / n - r_mean * r_mean;
    if (!(r_var > 1e-6) || !(l_sq > 1e-6)) return false;
    gain = std::sqrt(l_sq / n / r_var);
    offset = l_mean - gain * r_mean;
  }
  Eigen::Matrix4d h;
  double residual_sq = 0.0;
  int iteration = 0;
  bool converged = false;
  for (; iteration < options.max_iterations; ++iteration) {
    h.setZero();
    Eigen::Vector4d g = Eigen::Vector4d::Zero();
    residual_sq = 0.0;
    for (int y = -half, k = 0; y <= half; ++y) {
      const double along = s + shear * y;
      const double bx = c0.x() + along * t.x(), by = c0.y() + along * t.y() + y;
      for (int x = -half; x <= half; ++x, ++k) {
        const double px = bx + x;
        const float r = Bilinear(right, px, by);
        // The derivative along the curve, from taps half a pixel either side.
        const float dr = Bilinear(right, px + 0.5 * t.x(), by + 0.5 * t.y()) -
                         Bilinear(right, px - 0.5 * t.x(), by - 0.5 * t.y());
        const double e = gain * r + offset - l[k];
        Eigen::Vector4d j;
        if (options.shear) {
          j << gain * dr, gain * dr * y, r, 1.0;
        } else {
          j << gain * dr, r, 1.0, 0.0;
        }
        h.noalias() += j * j.transpose();
        g.noalias() += j * e;
        residual_sq += e * e;
      }
    }
    const Eigen::MatrixXd hp = h.topLeftCorner(params, params);
    const Eigen::LDLT<Eigen::MatrixXd> solver(hp);
    if (solver.info() != Eigen::Success || !(h(0, 0) > 1e-9)) return false;
    const Eigen::VectorXd delta = -solver.solve(g.head(params));
    if (!delta.allFinite()) return false;
    s += delta(0);
    if (options.shear) {
      shear = std::clamp(shear + delta(1), -0.5, 0.5);
      gain += delta(2);
      offset += delta(3);
    } else {
      gain += delta(1);
      offset += delta(2);
    }
    if (std::abs(s) > options.max_shift_px || !(gain > 0.0) || !inside(std::abs(s) + std::abs(shear) * half)) {
      return false;
    }
    if (std::abs(delta(0)) < 0.005) {
      converged = true;
      ++iteration;
      break;
    }
  }
  if (!converged) return false;
  // The shift's variance: the residual's per-pixel variance times the shift's term of the
  // inverse normal matrix (a texture that hardly changes along the curve makes it large).
  const Eigen::MatrixXd hp = h.topLeftCorner(params, params);
  const Eigen::MatrixXd covariance = hp.inverse();
  const double dof = std::max(1, n - params);
  const double sigma = std::sqrt(std::max(0.0, residual_sq / dof * covariance(0, 0)));
  if (!std::isfinite(sigma)) return false;

  // Back onto the curve (the tangent is straight only to first order) and score the windows.
  Eigen::Vector2d end = c0 + s * t, on_curve, tangent;
  if (!geometry.RightCurveNear(u1, v1, end.x(), end.y(), &on_curve, &tangent)) return false;
  double sl = 0.0, sr = 0.0, srr = 0.0, slr = 0.0, sll = 0.0;
  for (int y = -half, k = 0; y <= half; ++y) {
    const double along = shear * y;
    const double bx = on_curve.x() + along * tangent.x(), by = on_curve.y() + along * tangent.y() + y;
    for (int x = -half; x <= half; ++x, ++k) {
      const double r = Bilinear(right, bx + x, by);
      sl += l[k];
      sr += r;
      srr += r * r;
      sll += static_cast<double>(l[k]) * l[k];
      slr += l[k] * r;
    }
  }
  const double var_l = sll - sl * sl / n, var_r = srr - sr * sr / n;
  out->score = var_l > 0.0 && var_r > 0.0 ? static_cast<float>((slr - sl * sr / n) / std::sqrt(var_l * var_r)) : -1.f;
  out->u2 = on_curve.x();
  out->v2 = on_curve.y();
  out->shift_px = s;
  out->start_off_curve_px = std::hypot(u2 - c0.x(), v2 - c0.y());
  out->sigma_px = sigma;
  out->shear = shear;
  out->iterations = iteration;
  return true;
}

bool RefineMatchForOptions(const proto::TerrainMapOptions& options, const cv::Mat& left, const cv::Mat& right,
                           int u1, int v1, const StereoGeometry& geometry, float* u2, float* v2) {
  EpipolarRefineOptions o;
  o.max_iterations = static_cast<int>(options.epipolar_refine_iterations());
  o.shear = options.epipolar_refine_shear();
  o.max_shift_px = options.epipolar_refine_max_shift_px();
  EpipolarRefineResult r;
  if (!RefineAlongEpipolar(left, right, u1, v1, static_cast<int>(options.correlation_window()) / 2, geometry, *u2, *v2,
                           o, &r)) {
    return false;
  }
  if (options.epipolar_refine_max_sigma_px() > 0.0 && r.sigma_px > options.epipolar_refine_max_sigma_px()) return false;
  *u2 = static_cast<float>(r.u2);
  *v2 = static_cast<float>(r.v2);
  return true;
}

}  // namespace rover
