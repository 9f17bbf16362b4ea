#include "rover_server/ground_truth/sky_calibration.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <google/protobuf/text_format.h>
#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rover_server/calibration/stereo_calibration.h"

namespace rover {
namespace {

int TermCount(int degree) { return (degree + 1) * (degree + 2) / 2; }

// Monomials a^i b^j, by total degree, then falling power of a.
Eigen::VectorXd Monomials(double a, double b, int degree) {
  Eigen::VectorXd m(TermCount(degree));
  int k = 0;
  for (int d = 0; d <= degree; ++d) {
    for (int j = 0; j <= d; ++j) m[k++] = std::pow(a, d - j) * std::pow(b, j);
  }
  return m;
}

int TermIndex(int i, int j) {  // a^i b^j
  const int d = i + j;
  return d * (d + 1) / 2 + j;
}

double Binomial(int n, int k) {
  double r = 1.0;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r;
}

// Coefficients in raw (a, b) of a polynomial written in ((a - a0) / sa, (b - b0) / sb).
Eigen::VectorXd ExpandToRaw(const Eigen::VectorXd& c, int degree, double a0, double sa, double b0, double sb) {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(c.size());
  for (int d = 0; d <= degree; ++d) {
    for (int j = 0; j <= d; ++j) {
      const int i = d - j;
      const double coef = c[TermIndex(i, j)] / (std::pow(sa, i) * std::pow(sb, j));
      for (int p = 0; p <= i; ++p) {
        for (int q = 0; q <= j; ++q) {
          out[TermIndex(p, q)] += coef * Binomial(i, p) * std::pow(-a0, i - p) * Binomial(j, q) * std::pow(-b0, j - q);
        }
      }
    }
  }
  return out;
}

struct Fit2 {
  Eigen::VectorXd first, second;
};

// Least squares of targets (2D) on monomials of normalized inputs.
Fit2 FitPolynomial(const std::vector<Eigen::Vector2d>& in, const std::vector<Eigen::Vector2d>& target, int degree,
                   double a0, double b0, double scale) {
  Eigen::MatrixXd a(in.size(), TermCount(degree));
  Eigen::MatrixXd b(in.size(), 2);
  for (std::size_t i = 0; i < in.size(); ++i) {
    a.row(i) = Monomials((in[i].x() - a0) / scale, (in[i].y() - b0) / scale, degree).transpose();
    b.row(i) = target[i].transpose();
  }
  const Eigen::MatrixXd x = a.colPivHouseholderQr().solve(b);
  return {x.col(0), x.col(1)};
}

void Assign(google::protobuf::RepeatedField<double>* out, const Eigen::VectorXd& v) {
  out->Clear();
  for (int i = 0; i < v.size(); ++i) out->Add(v[i]);
}

Eigen::Vector2d Fine(const google::protobuf::RepeatedField<double>& cx, const google::protobuf::RepeatedField<double>& cy,
                     int degree, double a, double b) {
  return {EvaluatePolynomial(cx, degree, a, b), EvaluatePolynomial(cy, degree, a, b)};
}

Eigen::Vector2d FineYardFromPixel(const proto::SkyCameraCalibration& c, const Eigen::Vector2d& px) {
  const double a = (px.x() - c.pixel_u0()) / c.pixel_scale(), b = (px.y() - c.pixel_v0()) / c.pixel_scale();
  const Eigen::Vector2d n = Fine(c.fine_x_from_pixel(), c.fine_y_from_pixel(), static_cast<int>(c.fine_degree()), a, b);
  return {c.yard_x0_m() + c.yard_scale_m() * n.x(), c.yard_y0_m() + c.yard_scale_m() * n.y()};
}

Eigen::Vector2d FinePixelFromYard(const proto::SkyCameraCalibration& c, const Eigen::Vector2d& xy) {
  const double a = (xy.x() - c.yard_x0_m()) / c.yard_scale_m(), b = (xy.y() - c.yard_y0_m()) / c.yard_scale_m();
  const Eigen::Vector2d n =
      Fine(c.fine_column_from_yard(), c.fine_row_from_yard(), static_cast<int>(c.fine_degree()), a, b);
  return {c.pixel_u0() + c.pixel_scale() * n.x(), c.pixel_v0() + c.pixel_scale() * n.y()};
}

}  // namespace

proto::SkyCalibrationOptions DefaultSkyCalibrationOptions() {
  proto::SkyCalibrationOptions o;
  o.mutable_mat()->set_cols(9);
  o.mutable_mat()->set_rows(9);
  o.mutable_mat()->set_spacing_m(0.10);
  o.mutable_mat()->set_dot_diameter_m(0.02);
  o.set_camera_height_m(3.5);
  o.set_fine_degree(7);
  o.set_dot_threshold_dn(35.0);
  o.set_max_dot_error_px(1.5);
  return o;
}

Status ValidateSkyCalibrationOptions(const proto::SkyCalibrationOptions& o) {
  if (o.mat().cols() < 3 || o.mat().rows() < 3) return Status::Error("mat cols and rows must be >= 3");
  if (!(o.mat().spacing_m() > 0.0)) return Status::Error("mat spacing_m must be > 0");
  if (!(o.camera_height_m() > 0.5)) return Status::Error("camera_height_m must be > 0.5 m");
  if (o.fine_degree() < 3 || o.fine_degree() > 9) return Status::Error("fine_degree must be in [3, 9]");
  if (!(o.dot_threshold_dn() > 0.0 && o.dot_threshold_dn() < 255.0)) return Status::Error("dot_threshold_dn must be in (0, 255)");
  if (!(o.max_dot_error_px() > 0.0)) return Status::Error("max_dot_error_px must be > 0");
  return Status::Ok();
}

StatusOr<std::vector<MatPlacement>> ReadMatPlacements(const std::string& list_path) {
  std::ifstream in(list_path);
  if (!in) return Status::Error(list_path + ": cannot open the list of mat placements");
  const std::filesystem::path dir = std::filesystem::path(list_path).parent_path();
  std::vector<MatPlacement> out;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    std::string image;
    if (!(fields >> image)) continue;
    double x, y, yaw_deg;
    std::string extra;
    if (!(fields >> x >> y >> yaw_deg) || (fields >> extra) || !std::isfinite(x) || !std::isfinite(y) ||
        !std::isfinite(yaw_deg)) {
      return Status::Error(list_path + ":" + std::to_string(number) + ": expected 'image x_m y_m yaw_deg'");
    }
    const std::filesystem::path path =
        std::filesystem::path(image).is_absolute() ? std::filesystem::path(image) : dir / image;
    out.push_back({path.string(), Pose2{x, y, DegToRad(yaw_deg)}});
  }
  if (out.empty()) return Status::Error(list_path + ": no mat placements");
  return out;
}

std::vector<Eigen::Vector2d> DetectMatDots(const cv::Mat& gray, double threshold_dn) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(gray > threshold_dn, labels, stats, centroids, 4);
  // Dots of 2 cm are a few pixels; anything larger is floor, the mat's margin or clutter.
  const int max_area = std::max(16, static_cast<int>(gray.total() / 4000));
  std::vector<Eigen::Vector3d> sums(n, Eigen::Vector3d::Zero());
  for (int v = 0; v < gray.rows; ++v) {
    const int* l = labels.ptr<int>(v);
    const std::uint8_t* g = gray.ptr<std::uint8_t>(v);
    for (int u = 0; u < gray.cols; ++u) {
      if (l[u] == 0) continue;
      const double w = g[u] - 0.5 * threshold_dn;
      sums[l[u]] += Eigen::Vector3d(w * u, w * v, w);
    }
  }
  std::vector<Eigen::Vector2d> dots;
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    if (area > max_area || x == 0 || y == 0 || x + w == gray.cols || y + h == gray.rows) continue;
    dots.emplace_back(sums[i].x() / sums[i].z(), sums[i].y() / sums[i].z());
  }
  return dots;
}

StatusOr<std::vector<SkyDot>> AssociateMatDots(const std::vector<std::vector<Eigen::Vector2d>>& dots_per_view,
                                               const std::vector<MatPlacement>& placements,
                                               const proto::FloorMatGeometry& mat,
                                               std::vector<std::string>* skipped) {
  const int cols = static_cast<int>(mat.cols()), rows = static_cast<int>(mat.rows());
  // Coarse affine pixel -> yard from each view's dot centroid and its mat's centre.
  std::vector<Eigen::Vector2d> centroid_px, centre_m;
  for (std::size_t v = 0; v < placements.size(); ++v) {
    if (dots_per_view[v].size() < static_cast<std::size_t>(cols * rows / 2)) continue;
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& d : dots_per_view[v]) c += d;
    centroid_px.push_back(c / dots_per_view[v].size());
    centre_m.emplace_back(placements[v].T_yard_mat.x_m, placements[v].T_yard_mat.y_m);
  }
  if (centroid_px.size() < 3) {
    return Status::Error("need at least 3 views with most of the mat's dots found, have " +
                         std::to_string(centroid_px.size()));
  }
  Eigen::MatrixXd a(centroid_px.size(), 3);
  Eigen::MatrixXd b(centroid_px.size(), 2);
  for (std::size_t i = 0; i < centroid_px.size(); ++i) {
    a.row(i) << centroid_px[i].x(), centroid_px[i].y(), 1.0;
    b.row(i) = centre_m[i].transpose();
  }
  const Eigen::MatrixXd affine = a.colPivHouseholderQr().solve(b);  // 3 x 2
  const Eigen::Matrix2d linear = affine.topRows<2>().transpose();   // yard delta per pixel delta

  std::vector<SkyDot> out;
  for (std::size_t v = 0; v < placements.size(); ++v) {
    const std::vector<Eigen::Vector2d>& dots = dots_per_view[v];
    auto skip = [&](const std::string& why) {
      if (skipped) skipped->push_back(placements[v].image_path + ": " + why);
    };
    if (dots.size() < static_cast<std::size_t>(cols * rows / 2)) {
      skip("only " + std::to_string(dots.size()) + " dots found");
      continue;
    }
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& d : dots) c += d;
    c /= dots.size();
    auto nearest = [&](const Eigen::Vector2d& p, int exclude, double* distance) {
      int best = -1;
      double best_d = 1e30;
      for (int i = 0; i < static_cast<int>(dots.size()); ++i) {
        const double dd = (dots[i] - p).norm();
        if (i != exclude && dd < best_d) {
          best_d = dd;
          best = i;
        }
      }
      *distance = best_d;
      return best;
    };
    double unused;
    const int start = nearest(c, -1, &unused);
    // The start dot's four nearest neighbours span the local lattice; the mat's axes in the yard
    // say which is its row direction and which way is +.
    std::vector<std::pair<double, int>> by_distance;
    for (int i = 0; i < static_cast<int>(dots.size()); ++i) {
      if (i != start) by_distance.emplace_back((dots[i] - dots[start]).norm(), i);
    }
    std::sort(by_distance.begin(), by_distance.end());
    const double yaw = placements[v].T_yard_mat.yaw_rad;
    const Eigen::Vector2d axis_x(std::cos(yaw), std::sin(yaw)), axis_y(-std::sin(yaw), std::cos(yaw));
    Eigen::Vector2d step_x = Eigen::Vector2d::Zero(), step_y = Eigen::Vector2d::Zero();
    double best_x = 0.0, best_y = 0.0;
    for (int k = 0; k < std::min<int>(8, by_distance.size()); ++k) {
      const Eigen::Vector2d e = dots[by_distance[k].second] - dots[start];
      const Eigen::Vector2d yard = (linear * e).normalized();
      if (yard.dot(axis_x) > best_x) {
        best_x = yard.dot(axis_x);
        step_x = e;
      }
      if (yard.dot(axis_y) > best_y) {
        best_y = yard.dot(axis_y);
        step_y = e;
      }
    }
    if (best_x < 0.7 || best_y < 0.7) {
      skip("the mat's lattice does not line up with its placement's yaw");
      continue;
    }
    // Breadth-first walk over grid indices, predicting each neighbour by continuing the local
    // lattice step (the lens changes it gradually across the mat).
    std::map<std::pair<int, int>, int> found;  // (col, row) relative to the start -> dot
    std::vector<bool> used(dots.size(), false);
    std::deque<std::pair<int, int>> queue;
    found[{0, 0}] = start;
    used[start] = true;
    queue.push_back({0, 0});
    while (!queue.empty()) {
      const auto [i, j] = queue.front();
      queue.pop_front();
      const Eigen::Vector2d p = dots[found[{i, j}]];
      for (const auto& [di, dj] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
        const std::pair<int, int> next{i + di, j + dj};
        if (found.count(next) || std::abs(next.first) >= cols || std::abs(next.second) >= rows) continue;
        const auto back = found.find({i - di, j - dj});
        const Eigen::Vector2d step = back != found.end() ? Eigen::Vector2d(p - dots[back->second])
                                                         : Eigen::Vector2d(di * step_x + dj * step_y);
        double distance;
        const int k = nearest(p + step, -1, &distance);
        if (k < 0 || used[k] || distance > 0.35 * step.norm()) continue;
        found[next] = k;
        used[k] = true;
        queue.push_back(next);
      }
    }
    int min_i = 1 << 20, max_i = -(1 << 20), min_j = 1 << 20, max_j = -(1 << 20);
    for (const auto& [ij, k] : found) {
      min_i = std::min(min_i, ij.first);
      max_i = std::max(max_i, ij.first);
      min_j = std::min(min_j, ij.second);
      max_j = std::max(max_j, ij.second);
    }
    // The walk started at the dot nearest the centroid; the extent says which dot that was.
    if (max_i - min_i != cols - 1 || max_j - min_j != rows - 1 ||
        found.size() < static_cast<std::size_t>(cols * rows * 3 / 4)) {
      skip("walked " + std::to_string(found.size()) + " dots, not the " + std::to_string(cols) + " x " +
           std::to_string(rows) + " mat");
      continue;
    }
    const double cos_yaw = std::cos(yaw), sin_yaw = std::sin(yaw);
    for (const auto& [ij, k] : found) {
      const double u = (ij.first - min_i - 0.5 * (cols - 1)) * mat.spacing_m();
      const double w = (ij.second - min_j - 0.5 * (rows - 1)) * mat.spacing_m();
      SkyDot dot;
      dot.pixel = dots[k];
      dot.yard_m = {placements[v].T_yard_mat.x_m + cos_yaw * u - sin_yaw * w,
                    placements[v].T_yard_mat.y_m + sin_yaw * u + cos_yaw * w};
      dot.view = static_cast<int>(v);
      out.push_back(dot);
    }
  }
  if (out.empty()) return Status::Error("no view's mat could be identified");
  return out;
}

double EvaluatePolynomial(const google::protobuf::RepeatedField<double>& c, int degree, double a, double b) {
  if (c.size() != TermCount(degree)) return std::nan("");
  double sum = 0.0;
  int k = 0;
  for (int d = 0; d <= degree; ++d) {
    for (int j = 0; j <= d; ++j) sum += c[k++] * std::pow(a, d - j) * std::pow(b, j);
  }
  return sum;
}

StatusOr<proto::SkyCameraCalibration> FitSkyCalibration(const std::vector<SkyDot>& all_dots, int image_width,
                                                        int image_height, const proto::SkyCalibrationOptions& o) {
  if (Status s = ValidateSkyCalibrationOptions(o); !s.ok()) return s;
  const int degree = static_cast<int>(o.fine_degree());
  std::vector<SkyDot> dots = all_dots;
  proto::SkyCameraCalibration c;
  c.set_image_width(image_width);
  c.set_image_height(image_height);
  c.set_fine_degree(degree);
  c.set_pixel_u0(0.5 * (image_width - 1));
  c.set_pixel_v0(0.5 * (image_height - 1));
  c.set_pixel_scale(0.5 * image_width);
  c.set_camera_height_m(o.camera_height_m());
  for (int pass = 0; pass < 3; ++pass) {
    if (dots.size() < static_cast<std::size_t>(3 * TermCount(degree))) {
      return Status::Error("only " + std::to_string(dots.size()) + " dots to fit a degree-" + std::to_string(degree) +
                           " model");
    }
    double x_min = 1e30, x_max = -1e30, y_min = 1e30, y_max = -1e30;
    std::vector<Eigen::Vector2d> px, xy;
    for (const SkyDot& d : dots) {
      px.push_back(d.pixel);
      xy.push_back(d.yard_m);
      x_min = std::min(x_min, d.yard_m.x());
      x_max = std::max(x_max, d.yard_m.x());
      y_min = std::min(y_min, d.yard_m.y());
      y_max = std::max(y_max, d.yard_m.y());
    }
    c.set_covered_x_min_m(x_min);
    c.set_covered_x_max_m(x_max);
    c.set_covered_y_min_m(y_min);
    c.set_covered_y_max_m(y_max);
    c.set_yard_x0_m(0.5 * (x_min + x_max));
    c.set_yard_y0_m(0.5 * (y_min + y_max));
    c.set_yard_scale_m(std::max(0.5 * std::max(x_max - x_min, y_max - y_min), 0.1));
    // Fine model, normalized both ways.
    std::vector<Eigen::Vector2d> xy_n, px_n;
    for (std::size_t i = 0; i < dots.size(); ++i) {
      xy_n.emplace_back((xy[i].x() - c.yard_x0_m()) / c.yard_scale_m(), (xy[i].y() - c.yard_y0_m()) / c.yard_scale_m());
      px_n.emplace_back((px[i].x() - c.pixel_u0()) / c.pixel_scale(), (px[i].y() - c.pixel_v0()) / c.pixel_scale());
    }
    const Fit2 to_yard = FitPolynomial(px, xy_n, degree, c.pixel_u0(), c.pixel_v0(), c.pixel_scale());
    const Fit2 to_pixel = FitPolynomial(xy, px_n, degree, c.yard_x0_m(), c.yard_y0_m(), c.yard_scale_m());
    Assign(c.mutable_fine_x_from_pixel(), to_yard.first);
    Assign(c.mutable_fine_y_from_pixel(), to_yard.second);
    Assign(c.mutable_fine_column_from_yard(), to_pixel.first);
    Assign(c.mutable_fine_row_from_yard(), to_pixel.second);
    // The thesis's cubics, fitted normalized and expanded to raw pixels and metres for the wire.
    const double pixel_scale = c.pixel_scale();
    const Fit2 cubic_yard = FitPolynomial(px, xy, 3, c.pixel_u0(), c.pixel_v0(), pixel_scale);
    const Fit2 cubic_pixel = FitPolynomial(xy, px, 3, c.yard_x0_m(), c.yard_y0_m(), c.yard_scale_m());
    Assign(c.mutable_x_from_pixel(),
           ExpandToRaw(cubic_yard.first, 3, c.pixel_u0(), pixel_scale, c.pixel_v0(), pixel_scale));
    Assign(c.mutable_y_from_pixel(),
           ExpandToRaw(cubic_yard.second, 3, c.pixel_u0(), pixel_scale, c.pixel_v0(), pixel_scale));
    Assign(c.mutable_column_from_yard(), ExpandToRaw(cubic_pixel.first, 3, c.yard_x0_m(), c.yard_scale_m(),
                                                     c.yard_y0_m(), c.yard_scale_m()));
    Assign(c.mutable_row_from_yard(), ExpandToRaw(cubic_pixel.second, 3, c.yard_x0_m(), c.yard_scale_m(),
                                                  c.yard_y0_m(), c.yard_scale_m()));
    // Residuals; drop the dots far from the fine model (a mis-associated or merged blob) and refit.
    double fine2 = 0, fine_max = 0, cubic2 = 0, cubic_max = 0, fine_px2 = 0, cubic_px2 = 0;
    std::vector<SkyDot> kept;
    for (const SkyDot& d : dots) {
      const double e_fine = (FineYardFromPixel(c, d.pixel) - d.yard_m).norm();
      const Eigen::Vector2d cubic(EvaluatePolynomial(c.x_from_pixel(), 3, d.pixel.x(), d.pixel.y()),
                                  EvaluatePolynomial(c.y_from_pixel(), 3, d.pixel.x(), d.pixel.y()));
      const double e_cubic = (cubic - d.yard_m).norm();
      const double e_fine_px = (FinePixelFromYard(c, d.yard_m) - d.pixel).norm();
      const Eigen::Vector2d cubic_px(EvaluatePolynomial(c.column_from_yard(), 3, d.yard_m.x(), d.yard_m.y()),
                                     EvaluatePolynomial(c.row_from_yard(), 3, d.yard_m.x(), d.yard_m.y()));
      fine2 += e_fine * e_fine;
      cubic2 += e_cubic * e_cubic;
      fine_px2 += e_fine_px * e_fine_px;
      cubic_px2 += (cubic_px - d.pixel).squaredNorm();
      fine_max = std::max(fine_max, e_fine);
      cubic_max = std::max(cubic_max, e_cubic);
      if (e_fine_px <= o.max_dot_error_px()) kept.push_back(d);
    }
    const double n = static_cast<double>(dots.size());
    c.set_fine_rms_m(std::sqrt(fine2 / n));
    c.set_fine_max_m(fine_max);
    c.set_cubic_rms_m(std::sqrt(cubic2 / n));
    c.set_cubic_max_m(cubic_max);
    c.set_fine_rms_px(std::sqrt(fine_px2 / n));
    c.set_cubic_rms_px(std::sqrt(cubic_px2 / n));
    c.set_dots(static_cast<std::uint32_t>(dots.size()));
    if (kept.size() == dots.size()) break;
    dots = std::move(kept);
  }
  std::vector<int> views;
  for (const SkyDot& d : dots) views.push_back(d.view);
  std::sort(views.begin(), views.end());
  c.set_views(static_cast<std::uint32_t>(std::unique(views.begin(), views.end()) - views.begin()));
  const Eigen::Vector2d nadir = FineYardFromPixel(c, {c.pixel_u0(), c.pixel_v0()});
  c.set_nadir_x_m(nadir.x());
  c.set_nadir_y_m(nadir.y());
  return c;
}

StatusOr<proto::SkyCameraCalibration> CalibrateSkyCamera(const std::vector<MatPlacement>& placements,
                                                         const proto::SkyCalibrationOptions& options,
                                                         std::vector<std::string>* skipped) {
  if (Status s = ValidateSkyCalibrationOptions(options); !s.ok()) return s;
  std::vector<std::vector<Eigen::Vector2d>> dots;
  cv::Size size;
  for (const MatPlacement& p : placements) {
    const cv::Mat image = cv::imread(p.image_path, cv::IMREAD_GRAYSCALE);
    if (image.empty()) return Status::Error(p.image_path + ": cannot read the image");
    if (size.area() == 0) size = image.size();
    if (image.size() != size) {
      return Status::Error(p.image_path + ": the image is " + std::to_string(image.cols) + "x" +
                           std::to_string(image.rows) + " but the first view is " + std::to_string(size.width) + "x" +
                           std::to_string(size.height));
    }
    dots.push_back(DetectMatDots(image, options.dot_threshold_dn()));
  }
  StatusOr<std::vector<SkyDot>> associated = AssociateMatDots(dots, placements, options.mat(), skipped);
  if (!associated.ok()) return associated.status();
  return FitSkyCalibration(*associated, size.width, size.height, options);
}

Eigen::Vector2d YardFromPixel(const proto::SkyCameraCalibration& c, const Eigen::Vector2d& pixel, double height_m) {
  const Eigen::Vector2d floor = FineYardFromPixel(c, pixel);
  const Eigen::Vector2d nadir(c.nadir_x_m(), c.nadir_y_m());
  return nadir + (floor - nadir) * (c.camera_height_m() - height_m) / c.camera_height_m();
}

Eigen::Vector2d PixelFromYard(const proto::SkyCameraCalibration& c, const Eigen::Vector2d& yard_m, double height_m) {
  const Eigen::Vector2d nadir(c.nadir_x_m(), c.nadir_y_m());
  const Eigen::Vector2d floor = nadir + (yard_m - nadir) * c.camera_height_m() / (c.camera_height_m() - height_m);
  return FinePixelFromYard(c, floor);
}

Status WriteSkyCalibration(const proto::SkyCameraCalibration& calibration, const std::string& path) {
  std::string text;
  if (!google::protobuf::TextFormat::PrintToString(calibration, &text)) {
    return Status::Error(path + ": cannot format the calibration");
  }
  text = "# proto-file: proto/calibration.proto\n# proto-message: rover.proto.SkyCameraCalibration\n" + text;
  return WriteAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp);
    out << text;
    out.close();
    return out ? Status::Ok() : Status::Error(path + ": cannot write");
  });
}

StatusOr<proto::SkyCameraCalibration> ReadSkyCalibration(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open the sky calibration");
  std::stringstream text;
  text << in.rdbuf();
  proto::SkyCameraCalibration c;
  if (!google::protobuf::TextFormat::ParseFromString(text.str(), &c)) {
    return Status::Error(path + ": not a SkyCameraCalibration text proto");
  }
  if (c.image_width() == 0 || c.image_height() == 0) return Status::Error(path + ": missing image_width/image_height");
  const int fine = TermCount(static_cast<int>(c.fine_degree()));
  const std::pair<const char*, int> lists[] = {
      {"column_from_yard", c.column_from_yard_size()}, {"row_from_yard", c.row_from_yard_size()},
      {"x_from_pixel", c.x_from_pixel_size()},         {"y_from_pixel", c.y_from_pixel_size()}};
  for (const auto& [name, size] : lists) {
    if (size != 10) return Status::Error(path + ": '" + name + "' must have 10 coefficients, has " + std::to_string(size));
  }
  const std::pair<const char*, int> fine_lists[] = {{"fine_x_from_pixel", c.fine_x_from_pixel_size()},
                                                    {"fine_y_from_pixel", c.fine_y_from_pixel_size()},
                                                    {"fine_column_from_yard", c.fine_column_from_yard_size()},
                                                    {"fine_row_from_yard", c.fine_row_from_yard_size()}};
  if (c.fine_degree() < 3 || c.fine_degree() > 9) return Status::Error(path + ": 'fine_degree' must be in [3, 9]");
  for (const auto& [name, size] : fine_lists) {
    if (size != fine) {
      return Status::Error(path + ": '" + name + "' must have " + std::to_string(fine) + " coefficients, has " +
                           std::to_string(size));
    }
  }
  if (!(c.pixel_scale() > 0.0) || !(c.yard_scale_m() > 0.0)) return Status::Error(path + ": missing pixel_scale/yard_scale_m");
  if (!(c.camera_height_m() > 0.0)) return Status::Error(path + ": missing camera_height_m");
  return c;
}

proto::SkyImage MakeSkyImage(const proto::SkyCameraCalibration& calibration, const cv::Mat& image,
                             double rover_time_s) {
  proto::SkyImage sky;
  sky.set_rover_time_s(rover_time_s);
  std::vector<unsigned char> png;
  cv::imencode(".png", image, png);
  sky.mutable_image()->set_width(static_cast<std::uint32_t>(image.cols));
  sky.mutable_image()->set_height(static_cast<std::uint32_t>(image.rows));
  sky.mutable_image()->set_encoding(proto::Image::ENCODING_PNG);
  sky.mutable_image()->set_data(png.data(), png.size());
  *sky.mutable_column_from_yard() = calibration.column_from_yard();
  *sky.mutable_row_from_yard() = calibration.row_from_yard();
  *sky.mutable_x_from_pixel() = calibration.x_from_pixel();
  *sky.mutable_y_from_pixel() = calibration.y_from_pixel();
  return sky;
}

}  // namespace rover
