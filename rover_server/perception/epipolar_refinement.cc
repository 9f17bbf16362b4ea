#include "rover_server/perception/epipolar_refinement.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include <immintrin.h>

#include "rover_server/perception/integer_rounding.h"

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

// A bilinear tap of the right image: the sample at column offset x from p0 (the top-left pixel
// of the 2x2 cell, fractions fx and fy).
struct Tap {
  const unsigned char* p0;
  std::size_t step;
  float fx, fy;
  float At(int x) const {
    const unsigned char* a = p0 + x;
    const unsigned char* b = a + step;
    const float top = a[0] + fx * (a[1] - a[0]);
    return top + fy * (b[0] + fx * (b[1] - b[0]) - top);
  }
};

// p[x] + fx * (p[x + 1] - p[x]) for x = 0..7, the difference in integers, converted exactly.
__attribute__((target("avx2"))) inline __m256 RowEightAvx2(const unsigned char* p, float fx) {
  const __m256i here = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)));
  const __m256i next = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + 1)));
  return _mm256_add_ps(_mm256_cvtepi32_ps(here),
                       _mm256_mul_ps(_mm256_set1_ps(fx), _mm256_cvtepi32_ps(_mm256_sub_epi32(next, here))));
}

// Eight of a tap's samples from x0 on, lane by lane the float operations of Tap::At: the same
// values.
__attribute__((target("avx2"))) inline __m256 TapEightAvx2(const Tap& tap, int x0) {
  const unsigned char* a = tap.p0 + x0;
  const __m256 top = RowEightAvx2(a, tap.fx), bottom = RowEightAvx2(a + tap.step, tap.fx);
  return _mm256_add_ps(top, _mm256_mul_ps(_mm256_set1_ps(tap.fy), _mm256_sub_ps(bottom, top)));
}

// r[x] = centre.At(x) and dr[x] = plus.At(x) - minus.At(x) for x in [0, w) (and a few lanes past
// it), eight at a time. False, with nothing written, when the loads (nine bytes a row and block)
// would reach past the image's data, where the caller samples one at a time.
__attribute__((target("avx2")))
bool SampleRowAvx2(const Tap& centre, const Tap& plus, const Tap& minus, int w, const unsigned char* data_end,
                   float* r, float* dr) {
  const int blocks = (w + 7) / 8;
  for (const Tap* tap : {&centre, &plus, &minus}) {
    if (tap->p0 + tap->step + 8 * blocks + 1 > data_end) return false;
  }
  for (int b = 0; b < blocks; ++b) {
    _mm256_storeu_ps(r + 8 * b, TapEightAvx2(centre, 8 * b));
    _mm256_storeu_ps(dr + 8 * b, _mm256_sub_ps(TapEightAvx2(plus, 8 * b), TapEightAvx2(minus, 8 * b)));
  }
  return true;
}

}  // namespace

bool RefineAlongEpipolar(const cv::Mat& left, const cv::Mat& right, int u1, int v1, int half,
                         const StereoGeometry& geometry, double u2, double v2, const EpipolarRefineOptions& options,
                         EpipolarRefineResult* out) {
  if (half < 1 || 2 * half + 1 > kMaxWindow) return false;
  static const bool have_avx2 = __builtin_cpu_supports("avx2");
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

  // x = (shift along the curve, shear, gain, offset); without the shear its entry stays 0.
  Eigen::Vector4d x(0.0, 0.0, 1.0, 0.0);
  {
    // Gain and offset from the windows' moments at the start.
    double r_sum = 0.0, r_sq = 0.0, l_sq = 0.0;
    for (int y = -half, k = 0; y <= half; ++y) {
      for (int xx = -half; xx <= half; ++xx, ++k) {
        const float r = Bilinear(right, c0.x() + xx, c0.y() + y);
        r_sum += r;
        r_sq += r * r;
        l_sq += (l[k] - l_mean) * (l[k] - l_mean);
      }
    }
    const double r_mean = r_sum / n, r_var = r_sq / n - r_mean * r_mean;
    if (!(r_var > 1e-6) || !(l_sq > 1e-6)) return false;
    x(2) = std::sqrt(l_sq / n / r_var);
    x(3) = l_mean - x(2) * r_mean;
  }
  // The normal equations and the cost at x.
  Eigen::Matrix4d h;
  Eigen::Vector4d g;
  double l_sum = 0.0, l_sq_sum = 0.0;
  for (int k = 0; k < n; ++k) {
    l_sum += l[k];
    l_sq_sum += static_cast<double>(l[k]) * l[k];
  }
  auto linearise = [&](const Eigen::Vector4d& at) {
    const double s = at(0), shear = at(1), gain = at(2), offset = at(3);
    // The residual e = gain * r + offset - l is linear in the samples, so the normal equations
    // need only sums of products of r, its derivative along the curve dr and l, row by row (the
    // shear's Jacobian is dr times the row). The shift is the same along a row, so each row's
    // bilinear weights (of the sample and of the taps half a pixel either side along the
    // curve) are computed once.
    double dd[3] = {}, dr_r[3] = {}, dr_1[3] = {}, dr_l[3] = {};  // weighted by 1, y, y^2
    double rr = 0.0, r1 = 0.0, rl = 0.0;
    for (int y = -half, k = 0; y <= half; ++y) {
      const double along = s + shear * y;
      const double bx = c0.x() + along * t.x() - half, by = c0.y() + along * t.y() + y;
      auto tap = [&](double x, double yy) {
        const int ix = FloorToInt(x), iy = FloorToInt(yy);
        return Tap{right.ptr<unsigned char>(iy) + ix, right.step, static_cast<float>(x - ix), static_cast<float>(yy - iy)};
      };
      const Tap centre = tap(bx, by), plus = tap(bx + 0.5 * t.x(), by + 0.5 * t.y()),
                minus = tap(bx - 0.5 * t.x(), by - 0.5 * t.y());
      float row_dd = 0, row_dr_r = 0, row_dr = 0, row_dr_l = 0, row_rr = 0, row_r = 0, row_rl = 0;
      // The row's samples first (eight at a time where the CPU and the image allow), then the
      // sums in the order the scalar loop adds them: the same floats either way.
      float rs[16], drs[16];
      if (!(have_avx2 && SampleRowAvx2(centre, plus, minus, w, right.dataend, rs, drs))) {
        for (int x = 0; x < w; ++x) {
          rs[x] = centre.At(x);
          drs[x] = plus.At(x) - minus.At(x);
        }
      }
      for (int x = 0; x < w; ++x, ++k) {
        const float r = rs[x];
        const float dr = drs[x];
        row_dd += dr * dr;
        row_dr_r += dr * r;
        row_dr += dr;
        row_dr_l += dr * l[k];
        row_rr += r * r;
        row_r += r;
        row_rl += r * l[k];
      }
      const double weight[3] = {1.0, static_cast<double>(y), static_cast<double>(y) * y};
      for (int m = 0; m < 3; ++m) {
        dd[m] += weight[m] * row_dd;
        dr_r[m] += weight[m] * row_dr_r;
        dr_1[m] += weight[m] * row_dr;
        dr_l[m] += weight[m] * row_dr_l;
      }
      rr += row_rr;
      r1 += row_r;
      rl += row_rl;
    }
    // Sums of the residual against each Jacobian column: sum(dr * e) with the row weights m.
    auto dr_e = [&](int m) { return gain * dr_r[m] + offset * dr_1[m] - dr_l[m]; };
    const double r_e = gain * rr + offset * r1 - rl, one_e = gain * r1 + offset * n - l_sum;
    const double cost = gain * gain * rr + offset * offset * n + l_sq_sum + 2.0 * gain * offset * r1 -
                        2.0 * gain * rl - 2.0 * offset * l_sum;
    h.setZero();
    g.setZero();
    if (options.shear) {
      // Columns: gain dr, gain dr y, r, 1.
      h(0, 0) = gain * gain * dd[0];
      h(0, 1) = gain * gain * dd[1];
      h(1, 1) = gain * gain * dd[2];
      h(0, 2) = gain * dr_r[0];
      h(1, 2) = gain * dr_r[1];
      h(0, 3) = gain * dr_1[0];
      h(1, 3) = gain * dr_1[1];
      h(2, 2) = rr;
      h(2, 3) = r1;
      h(3, 3) = n;
      g << gain * dr_e(0), gain * dr_e(1), r_e, one_e;
    } else {
      // Columns: gain dr, r, 1.
      h(0, 0) = gain * gain * dd[0];
      h(0, 1) = gain * dr_r[0];
      h(0, 2) = gain * dr_1[0];
      h(1, 1) = rr;
      h(1, 2) = r1;
      h(2, 2) = n;
      h(3, 3) = 1.0;
      g << gain * dr_e(0), r_e, one_e, 0.0;
    }
    h.triangularView<Eigen::StrictlyLower>() = h.transpose();
    return std::max(0.0, cost);
  };
  auto feasible = [&](const Eigen::Vector4d& at) {
    return std::abs(at(0)) <= options.max_shift_px && at(2) > 0.0 && std::abs(at(1)) <= 0.5 &&
           inside(std::abs(at(0)) + std::abs(at(1)) * half);
  };
  // Gauss-Newton with step halving: bilinear sampling makes the cost piecewise smooth, with
  // kinks at whole pixels where plain Gauss-Newton steps to and fro forever. A step that does
  // not lower the cost is halved; the fit has converged when the shift's step is tiny.
  double cost = linearise(x);
  int iteration = 0;
  bool converged = false;
  constexpr double kTolerancePx = 0.01;
  while (iteration < options.max_iterations && !converged) {
    ++iteration;
    if (!(h(0, 0) > 1e-9)) return false;  // no texture along the curve
    // Fixed-size (no allocation); without the shear the fourth unknown is pinned to 0.
    const Eigen::LDLT<Eigen::Matrix4d> solver(h);
    if (solver.info() != Eigen::Success) return false;
    Eigen::Vector4d delta;
    const Eigen::Vector4d d = -solver.solve(g);
    if (!d.allFinite()) return false;
    if (options.shear) {
      delta = d;
    } else {
      delta << d(0), 0.0, d(1), d(2);  // (shift, gain, offset, pinned)
    }
    // At most half a pixel a step: far from the minimum the linearisation overshoots.
    if (std::abs(delta(0)) > 0.5) delta *= 0.5 / std::abs(delta(0));
    bool improved = false;
    for (int halving = 0; halving < 2; ++halving, delta *= 0.5) {
      const Eigen::Vector4d candidate = x + delta;
      // The minimum lies beyond the allowed shift: the fit has left the correlator's peak.
      if (std::abs(candidate(0)) > options.max_shift_px) return false;
      if (!feasible(candidate)) continue;
      const double candidate_cost = linearise(candidate);
      if (candidate_cost <= cost) {
        x = candidate;
        cost = candidate_cost;
        improved = true;
        break;
      }
    }
    if (!improved) {
      // Neither the Gauss-Newton step (a descent direction) nor its half lowers the cost: x sits
      // in the minimum, on one of the kinks, to within the step.
      converged = true;
      break;
    }
    if (std::abs(delta(0)) < kTolerancePx) converged = true;
  }
  if (!converged || !feasible(x)) return false;
  const double s = x(0), shear = x(1);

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
  // How much of the left window's texture varies along the curve: sin^2 of the angle between
  // a straight edge and the curve, about a half for texture without a direction.
  double along = 0.0, all = 0.0;
  for (int y = -half; y <= half; ++y) {
    const unsigned char* row = left.ptr<unsigned char>(v1 + y) + u1;
    const unsigned char* above = row - left.step;
    const unsigned char* below = row + left.step;
    for (int x = -half; x <= half; ++x) {
      if (u1 + x < 1 || u1 + x + 1 >= left.cols || v1 + y < 1 || v1 + y + 1 >= left.rows) continue;
      const double gx = 0.5 * (row[x + 1] - row[x - 1]), gy = 0.5 * (below[x] - above[x]);
      const double ga = gx * tangent.x() + gy * tangent.y();
      along += ga * ga;
      all += gx * gx + gy * gy;
    }
  }
  out->texture_along = all > 0.0 ? along / all : 0.0;
  out->u2 = on_curve.x();
  out->v2 = on_curve.y();
  out->shift_px = s;
  out->start_off_curve_px = std::hypot(u2 - c0.x(), v2 - c0.y());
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
  if (r.texture_along < options.epipolar_refine_min_texture_along()) return false;
  *u2 = static_cast<float>(r.u2);
  *v2 = static_cast<float>(r.v2);
  return true;
}

}  // namespace rover
