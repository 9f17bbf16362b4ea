#include "rover_server/calibration/stereo_calibration.h"

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rover_server/perception/calibrated_geometry.h"

namespace rover {
namespace {

using Points2 = std::vector<cv::Point2f>;
using Points3 = std::vector<cv::Point3f>;

StatusOr<std::vector<std::string>> Glob(const std::string& pattern, const char* flag) {
  glob_t g{};
  const int rc = glob(pattern.c_str(), GLOB_TILDE | GLOB_BRACE, nullptr, &g);
  std::vector<std::string> out;
  if (rc == 0) {
    for (std::size_t i = 0; i < g.gl_pathc; ++i) {
      if (std::filesystem::is_regular_file(g.gl_pathv[i])) out.emplace_back(g.gl_pathv[i]);
    }
  }
  globfree(&g);
  if (out.empty()) return Status::Error(std::string(flag) + " '" + pattern + "': no files match");
  std::sort(out.begin(), out.end());
  return out;
}

StatusOr<cv::Mat> ReadGray(const std::string& path) {
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return Status::Error(path + ": cannot read the image (" + e.what() + ")");
  }
  if (image.empty()) return Status::Error(path + ": cannot read the image (missing, or not a format OpenCV reads)");
  if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 257.0);
  if (image.depth() != CV_8U) return Status::Error(path + ": not an 8- or 16-bit image");
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2GRAY);
  if (image.channels() != 1) return Status::Error(path + ": unsupported number of channels");
  return image;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

int CalibrationFlags(const proto::StereoCalibrationOptions& o) {
  int flags = 0;
  switch (o.model()) {
    case proto::RADIAL2:
      flags |= cv::CALIB_FIX_K3;
      break;
    case proto::RATIONAL:
      flags |= cv::CALIB_RATIONAL_MODEL;
      break;
    default:
      break;
  }
  if (o.fix_principal_point()) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
  return flags;
}

const cv::TermCriteria kCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-9);

// Index of the view to drop, or -1: the worst, when it is far above the median of the others.
int WorstOutlier(const std::vector<double>& errors, const proto::StereoCalibrationOptions& o, double* threshold) {
  if (errors.empty()) return -1;
  const double median = Median(errors);
  *threshold = std::max(o.reject_floor_px(), o.reject_ratio() * median);
  const int worst = static_cast<int>(std::max_element(errors.begin(), errors.end()) - errors.begin());
  return errors[worst] > *threshold ? worst : -1;
}

char* Format(char* buffer, std::size_t size, const char* format, double a, double b) {
  std::snprintf(buffer, size, format, a, b);
  return buffer;
}

struct MonoResult {
  cv::Mat k, d;
  double rms = 0.0;
};

// One camera on the views listed in `active` (indices into `points`), dropping outliers from
// `active` (their reasons into `reasons`) until none is left.
StatusOr<MonoResult> CalibrateMono(const char* side, const std::vector<const Points2*>& points, const Points3& object,
                                   const cv::Size& size, const proto::StereoCalibrationOptions& o,
                                   std::vector<int>* active, std::vector<std::string>* reasons) {
  MonoResult result;
  while (true) {
    if (static_cast<int>(active->size()) < static_cast<int>(o.min_views())) {
      return Status::Error(std::string("only ") + std::to_string(active->size()) + " usable " + side +
                           " views (need " + std::to_string(o.min_views()) + ")");
    }
    std::vector<Points3> objects(active->size(), object);
    std::vector<Points2> image_points;
    for (int i : *active) image_points.push_back(*points[i]);
    cv::Mat rvecs, tvecs, std_in, std_ex, per_view;
    result.k = cv::Mat();
    result.d = cv::Mat();
    try {
      result.rms = cv::calibrateCamera(objects, image_points, size, result.k, result.d, rvecs, tvecs, std_in, std_ex,
                                       per_view, CalibrationFlags(o), kCriteria);
    } catch (const cv::Exception& e) {
      return Status::Error(std::string(side) + " camera calibration failed: " + e.what());
    }
    std::vector<double> errors(per_view.begin<double>(), per_view.end<double>());
    double threshold = 0.0;
    int worst = WorstOutlier(errors, o, &threshold);
    char text[160];
    if (worst >= 0) {
      Format(text, sizeof(text), " reprojection rms %.3f px > %.3f px", errors[worst], threshold);
    } else {
      // One mis-detected corner hides in a view's rms (1 of 54): look at the worst single corner
      // too, against a looser bound.
      const double corner_threshold = std::max(2.0 * o.reject_floor_px(), 4.0 * threshold);
      double worst_corner = 0.0;
      for (std::size_t v = 0; v < active->size(); ++v) {
        Points2 projected;
        cv::projectPoints(object, rvecs.row(static_cast<int>(v)), tvecs.row(static_cast<int>(v)), result.k, result.d,
                          projected);
        for (std::size_t j = 0; j < projected.size(); ++j) {
          const double e = cv::norm(projected[j] - image_points[v][j]);
          if (e > corner_threshold && e > worst_corner) {
            worst_corner = e;
            worst = static_cast<int>(v);
          }
        }
      }
      if (worst >= 0) Format(text, sizeof(text), " corner off by %.2f px > %.2f px", worst_corner, corner_threshold);
    }
    if (worst < 0 || static_cast<int>(active->size()) <= static_cast<int>(o.min_views())) break;
    (*reasons)[(*active)[worst]] = std::string(side) + text;
    active->erase(active->begin() + worst);
  }
  return result;
}

// Pixels of an undistorted pinhole image with the camera's own K.
Points2 UndistortToPixels(const Points2& points, const cv::Mat& k, const cv::Mat& d) {
  Points2 out;
  cv::undistortPoints(points, out, k, d, cv::noArray(), k);
  return out;
}

}  // namespace

proto::StereoCalibrationOptions DefaultStereoCalibrationOptions() {
  proto::StereoCalibrationOptions o;
  o.set_model(proto::RADIAL3);
  o.set_reject_ratio(3.0);
  o.set_reject_floor_px(0.5);
  o.set_min_views(5);
  o.set_max_detect_side_px(1600);
  return o;
}

Status ValidateStereoCalibrationOptions(const proto::StereoCalibrationOptions& o) {
  if (!(o.reject_ratio() > 1.0)) return Status::Error("reject_ratio must be > 1");
  if (!(o.reject_floor_px() >= 0.0)) return Status::Error("reject_floor_px must be >= 0");
  if (o.min_views() < 3) return Status::Error("min_views must be >= 3");
  if (o.max_detect_side_px() != 0 && o.max_detect_side_px() < 200) {
    return Status::Error("max_detect_side_px must be 0 (never downscale) or >= 200");
  }
  return Status::Ok();
}

StatusOr<proto::DistortionModel> ParseDistortionModel(const std::string& name) {
  if (name == "radial3") return proto::RADIAL3;
  if (name == "radial2") return proto::RADIAL2;
  if (name == "rational") return proto::RATIONAL;
  return Status::Error("--model '" + name + "': expected radial3, radial2 or rational");
}

std::string DistortionModelName(proto::DistortionModel model) {
  switch (model) {
    case proto::RADIAL2:
      return "radial2";
    case proto::RATIONAL:
      return "rational";
    default:
      return "radial3";
  }
}

StatusOr<std::vector<StereoViewFiles>> PairImageFiles(const std::string& left_glob, const std::string& right_glob) {
  StatusOr<std::vector<std::string>> left = Glob(left_glob, "--left");
  if (!left.ok()) return left.status();
  StatusOr<std::vector<std::string>> right = Glob(right_glob, "--right");
  if (!right.ok()) return right.status();
  if (left->size() != right->size()) {
    return Status::Error("--left '" + left_glob + "' matches " + std::to_string(left->size()) + " files but --right '" +
                         right_glob + "' matches " + std::to_string(right->size()) +
                         ": pairs are made in sorted order, so the counts must agree");
  }
  std::vector<StereoViewFiles> pairs;
  for (std::size_t i = 0; i < left->size(); ++i) {
    if ((*left)[i] == (*right)[i]) return Status::Error((*left)[i] + ": matched by both --left and --right");
    pairs.push_back({(*left)[i], (*right)[i]});
  }
  return pairs;
}

StatusOr<std::vector<StereoViewDetection>> DetectStereoViews(const std::vector<StereoViewFiles>& files,
                                                            const CalibrationPattern& pattern,
                                                            const proto::StereoCalibrationOptions& options,
                                                            cv::Size* image_size) {
  PatternDetectionOptions detection;
  detection.max_detect_side_px = static_cast<int>(options.max_detect_side_px());
  std::vector<StereoViewDetection> out;
  cv::Size size;
  std::string first_path;
  for (const StereoViewFiles& pair : files) {
    StereoViewDetection view;
    view.files = pair;
    for (int side = 0; side < 2; ++side) {
      const std::string& path = side == 0 ? pair.left_path : pair.right_path;
      StatusOr<cv::Mat> image = ReadGray(path);
      if (!image.ok()) return image.status();
      if (first_path.empty()) {
        size = image->size();
        first_path = path;
      } else if (image->size() != size) {
        return Status::Error(path + ": the image is " + std::to_string(image->cols) + "x" +
                             std::to_string(image->rows) + " but " + first_path + " is " + std::to_string(size.width) +
                             "x" + std::to_string(size.height) + ": every view must come from the same cameras");
      }
      (side == 0 ? view.left : view.right) =
          DetectPattern(*image, pattern, detection, side == 0 ? &view.left_why : &view.right_why);
    }
    if (view.left && view.right) AlignToReference(pattern, *view.left, &*view.right);
    out.push_back(std::move(view));
  }
  if (image_size) *image_size = size;
  return out;
}

StatusOr<StereoCalibrationResult> CalibrateStereo(const std::vector<StereoViewDetection>& views,
                                                  const CalibrationPattern& pattern, const cv::Size& image_size,
                                                  const proto::StereoCalibrationOptions& options) {
  if (Status s = ValidateStereoCalibrationOptions(options); !s.ok()) return s;
  const Points3 object = pattern.ObjectPoints();
  const int n = static_cast<int>(views.size());
  std::vector<std::string> reasons(n);
  std::vector<const Points2*> left_points(n, nullptr), right_points(n, nullptr);
  std::vector<int> left_active, right_active;
  int both = 0;
  for (int i = 0; i < n; ++i) {
    if (views[i].left) {
      left_points[i] = &*views[i].left;
      left_active.push_back(i);
    }
    if (views[i].right) {
      right_points[i] = &*views[i].right;
      right_active.push_back(i);
    }
    if (!views[i].left || !views[i].right) {
      reasons[i] = !views[i].left && !views[i].right ? "left and right images: " + views[i].left_why
                   : !views[i].left                  ? "left image: " + views[i].left_why
                                                     : "right image: " + views[i].right_why;
    } else {
      ++both;
    }
  }
  auto too_few = [&](const std::string& what) {
    std::ostringstream text;
    text << what << ": the " << pattern.ToString() << " pattern was found in both images of " << both << " of " << n
         << " pairs";
    int listed = 0;
    for (int i = 0; i < n && listed < 5; ++i) {
      if (!reasons[i].empty()) {
        text << "; " << views[i].files.left_path << ": " << reasons[i];
        ++listed;
      }
    }
    return Status::Error(text.str());
  };
  if (both < static_cast<int>(options.min_views())) {
    return too_few("too few views (need " + std::to_string(options.min_views()) + ")");
  }

  // Each camera on every view it saw: more views constrain its lens better than the pairs alone.
  StatusOr<MonoResult> left = CalibrateMono("left", left_points, object, image_size, options, &left_active, &reasons);
  if (!left.ok()) return too_few(left.status().message());
  StatusOr<MonoResult> right =
      CalibrateMono("right", right_points, object, image_size, options, &right_active, &reasons);
  if (!right.ok()) return too_few(right.status().message());

  std::vector<int> active;
  for (int i = 0; i < n; ++i) {
    const bool in_left = std::find(left_active.begin(), left_active.end(), i) != left_active.end();
    const bool in_right = std::find(right_active.begin(), right_active.end(), i) != right_active.end();
    if (in_left && in_right) active.push_back(i);
  }

  StereoCalibrationResult result;
  result.image_size = image_size;
  result.model = options.model() == proto::DISTORTION_MODEL_UNSPECIFIED ? proto::RADIAL3 : options.model();
  result.left_rms_px = left->rms;
  result.right_rms_px = right->rms;
  cv::Mat k1, d1, k2, d2, r, t, e, f;
  cv::Mat per_view;
  int flags = CalibrationFlags(options) | cv::CALIB_USE_INTRINSIC_GUESS;
  if (options.same_focal_length()) flags |= cv::CALIB_SAME_FOCAL_LENGTH;
  while (true) {
    if (static_cast<int>(active.size()) < static_cast<int>(options.min_views())) {
      return too_few("too few consistent pairs (need " + std::to_string(options.min_views()) + ")");
    }
    std::vector<Points3> objects(active.size(), object);
    std::vector<Points2> l, rr;
    for (int i : active) {
      l.push_back(*left_points[i]);
      rr.push_back(*right_points[i]);
    }
    left->k.copyTo(k1);
    left->d.copyTo(d1);
    right->k.copyTo(k2);
    right->d.copyTo(d2);
    try {
      result.rms_px = cv::stereoCalibrate(objects, l, rr, k1, d1, k2, d2, image_size, r, t, e, f, per_view, flags,
                                          kCriteria);
    } catch (const cv::Exception& ex) {
      return Status::Error(std::string("stereo calibration failed: ") + ex.what());
    }
    std::vector<double> errors;
    for (int i = 0; i < per_view.rows; ++i) {
      errors.push_back(std::sqrt(0.5 * (std::pow(per_view.at<double>(i, 0), 2) + std::pow(per_view.at<double>(i, 1), 2))));
    }
    double threshold = 0.0;
    const int worst = WorstOutlier(errors, options, &threshold);
    if (worst < 0 || static_cast<int>(active.size()) <= static_cast<int>(options.min_views())) break;
    char text[160];
    reasons[active[worst]] = Format(text, sizeof(text), "stereo reprojection rms %.3f px > %.3f px", errors[worst], threshold);
    active.erase(active.begin() + worst);
  }

  // The rig, through the camera model the rest of the rover uses.
  auto camera = [&](const cv::Mat& k, const cv::Mat& d) {
    DistortionCoefficients c;
    const double* dd = d.ptr<double>();
    const int count = static_cast<int>(d.total());
    c.k1 = dd[0];
    c.k2 = dd[1];
    c.p1 = dd[2];
    c.p2 = dd[3];
    c.k3 = count > 4 ? dd[4] : 0.0;
    if (count >= 8) {
      c.k4 = dd[5];
      c.k5 = dd[6];
      c.k6 = dd[7];
    }
    return CameraModel(image_size.width, image_size.height, k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2),
                       k.at<double>(1, 2), c);
  };
  result.rig.left = camera(k1, d1);
  result.rig.right = camera(k2, d2);
  cv::cv2eigen(r, result.rig.R_right_left);
  cv::cv2eigen(t, result.rig.T_right_left_m);

  // Epipolar errors of the matched corners, per view and overall. Measured in the images as
  // taken (through the lens), where the correlator searches: the distance of each corner from the
  // other corner's epipolar curve, to first order through the projection's Jacobian. (In
  // undistorted pixels a 120 deg lens stretches its periphery several times over, and the same
  // error would read many times larger there.)
  const Eigen::Matrix3d E = result.rig.Essential();
  const CalibratedGeometry geometry(result.rig);
  auto curve_distance_px = [](const CameraModel& camera, const Eigen::Vector3d& x, const Eigen::Vector3d& line) {
    // `line` in normalized coordinates (a x + b y + c = 0), `x` = (x, y, 1) the point's ray.
    const Eigen::Vector2d normal = line.head<2>() / line.head<2>().norm();
    const double distance = line.dot(x) / line.head<2>().norm();
    Eigen::Matrix2d jacobian;
    camera.Distort(x.head<2>(), &jacobian);
    const Eigen::Vector2d step_px = Eigen::Vector2d(camera.fx(), camera.fy()).cwiseProduct(jacobian * normal);
    return std::abs(distance) * step_px.norm();
  };
  double sum2 = 0.0, undistorted_sum2 = 0.0;
  int count = 0;
  const Eigen::Matrix3d F = result.rig.Fundamental();
  for (int i = 0; i < n; ++i) {
    StereoViewReport report;
    report.files = views[i].files;
    const auto pos = std::find(active.begin(), active.end(), i);
    report.used = pos != active.end();
    report.rejected_because = report.used ? "" : reasons[i].empty() ? "rejected" : reasons[i];
    if (report.used) {
      const int k = static_cast<int>(pos - active.begin());
      report.left_rms_px = per_view.at<double>(k, 0);
      report.right_rms_px = per_view.at<double>(k, 1);
      const Points2 ul = UndistortToPixels(*left_points[i], k1, d1);
      const Points2 ur = UndistortToPixels(*right_points[i], k2, d2);
      double view_sum2 = 0.0;
      for (std::size_t j = 0; j < ul.size(); ++j) {
        const cv::Point2f& pl = (*left_points[i])[j];
        const cv::Point2f& pr = (*right_points[i])[j];
        const Eigen::Vector3d x1 = result.rig.left.Unproject({pl.x, pl.y});
        const Eigen::Vector3d x2 = result.rig.right.Unproject({pr.x, pr.y});
        const double d_right = curve_distance_px(result.rig.right, x2, E * x1);
        const double d_left = curve_distance_px(result.rig.left, x1, E.transpose() * x2);
        view_sum2 += d_right * d_right + d_left * d_left;
        result.epipolar_max_px = std::max({result.epipolar_max_px, d_right, d_left});
        const Eigen::Vector3d m1(ul[j].x, ul[j].y, 1.0), m2(ur[j].x, ur[j].y, 1.0);
        const double residual = m2.dot(F * m1);
        const double u_right = residual / (F * m1).head<2>().norm();
        const double u_left = residual / (F.transpose() * m2).head<2>().norm();
        undistorted_sum2 += u_right * u_right + u_left * u_left;
        const EpipolarLine chord = geometry.RightLineFor(pl.x, pl.y);
        result.chord_band_px = std::max(result.chord_band_px, std::abs(chord.a * pr.x + chord.b * pr.y + chord.c));
      }
      report.epipolar_rms_px = std::sqrt(view_sum2 / (2.0 * ul.size()));
      sum2 += view_sum2;
      count += 2 * static_cast<int>(ul.size());
    }
    result.views.push_back(std::move(report));
  }
  result.epipolar_error_px = count > 0 ? std::sqrt(sum2 / count) : 0.0;
  result.epipolar_error_undistorted_px = count > 0 ? std::sqrt(undistorted_sum2 / count) : 0.0;
  result.views_used = static_cast<int>(active.size());
  result.views_rejected = n - result.views_used;
  return result;
}

Status WriteAtomically(const std::string& path, const std::function<Status(const std::string& tmp_path)>& write) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path tmp =
      target.parent_path() / ("." + target.filename().string() + ".partial" + target.extension().string());
  std::error_code error;
  if (!target.parent_path().empty() && !fs::is_directory(target.parent_path(), error)) {
    return Status::Error(path + ": the directory " + target.parent_path().string() + " does not exist");
  }
  Status written = write(tmp.string());
  if (written.ok()) {
    fs::rename(tmp, target, error);
    if (error) written = Status::Error(path + ": cannot move the finished file into place (" + error.message() + ")");
  }
  if (!written.ok()) fs::remove(tmp, error);
  return written;
}

Status WriteStereoCalibration(const StereoCalibrationResult& result, const std::string& path) {
  const cv::Mat k1 = OpenCvCameraMatrix(result.rig.left), d1 = OpenCvDistortion(result.rig.left);
  const cv::Mat k2 = OpenCvCameraMatrix(result.rig.right), d2 = OpenCvDistortion(result.rig.right);
  cv::Mat r, t;
  cv::eigen2cv(result.rig.R_right_left, r);
  cv::eigen2cv(result.rig.T_right_left_m, t);
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(k1, d1, k2, d2, result.image_size, r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0.0);
  return WriteAtomically(path, [&](const std::string& tmp) {
    return WriteStereoRigYaml(result.rig, tmp, [&](cv::FileStorage& fs) {
      fs << "R1" << r1 << "R2" << r2 << "P1" << p1 << "P2" << p2 << "Q" << q;
      fs << "distortion_model" << DistortionModelName(result.model);
      fs << "rms_px" << result.rms_px << "left_rms_px" << result.left_rms_px << "right_rms_px" << result.right_rms_px;
      fs << "epipolar_error_px" << result.epipolar_error_px << "epipolar_max_px" << result.epipolar_max_px;
      fs << "epipolar_error_undistorted_px" << result.epipolar_error_undistorted_px;
      fs << "chord_band_px" << result.chord_band_px;
      fs << "views_used" << result.views_used << "views_rejected" << result.views_rejected;
    });
  });
}

double SymmetricEpipolarDistancePx(const Eigen::Matrix3d& F, const cv::Point2f& left, const cv::Point2f& right) {
  const Eigen::Vector3d m1(left.x, left.y, 1.0), m2(right.x, right.y, 1.0);
  const double residual = std::abs(m2.dot(F * m1));
  return 0.5 * (residual / (F * m1).head<2>().norm() + residual / (F.transpose() * m2).head<2>().norm());
}

StatusOr<FundamentalFromMatches> EstimateFundamental(const std::vector<cv::Point2f>& left,
                                                     const std::vector<cv::Point2f>& right, double threshold_px) {
  if (left.size() != right.size() || left.size() < 8) return Status::Error("need at least 8 matched points");
  cv::Mat mask;
  cv::Mat f;
  try {
    f = cv::findFundamentalMat(left, right, cv::USAC_MAGSAC, threshold_px, 0.9999, 20000, mask);
  } catch (const cv::Exception& e) {
    return Status::Error(std::string("fundamental matrix estimation failed: ") + e.what());
  }
  if (f.rows != 3 || f.cols != 3) return Status::Error("no fundamental matrix fits the matches");
  FundamentalFromMatches out;
  cv::cv2eigen(f, out.F);
  double sum2 = 0.0;
  for (std::size_t i = 0; i < left.size(); ++i) {
    const bool in = mask.at<unsigned char>(static_cast<int>(i)) != 0;
    out.inlier.push_back(in);
    if (!in) continue;
    const double d = SymmetricEpipolarDistancePx(out.F, left[i], right[i]);
    sum2 += d * d;
    ++out.inliers;
  }
  out.rms_px = out.inliers > 0 ? std::sqrt(sum2 / out.inliers) : 0.0;
  return out;
}

std::string StereoCalibrationJson(const StereoCalibrationResult& result, const std::string& out_path) {
  auto quote = [](const std::string& s) {
    std::string out = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') out += '\\';
      if (static_cast<unsigned char>(c) >= 0x20) out += c;
    }
    return out + "\"";
  };
  std::ostringstream out;
  out.precision(6);
  out << "{\"rms_px\": " << result.rms_px << ", \"epipolar_error_px\": " << result.epipolar_error_px
      << ", \"views_used\": " << result.views_used << ", \"views_rejected\": " << result.views_rejected
      << ", \"epipolar_max_px\": " << result.epipolar_max_px
      << ", \"epipolar_error_undistorted_px\": " << result.epipolar_error_undistorted_px << ", \"chord_band_px\": " << result.chord_band_px
      << ", \"left_rms_px\": " << result.left_rms_px << ", \"right_rms_px\": " << result.right_rms_px
      << ", \"model\": " << quote(DistortionModelName(result.model)) << ", \"image_size\": ["
      << result.image_size.width << ", " << result.image_size.height << "], \"baseline_m\": " << result.rig.baseline_m()
      << ", \"out\": " << quote(out_path) << ", \"views\": [";
  for (std::size_t i = 0; i < result.views.size(); ++i) {
    const StereoViewReport& v = result.views[i];
    out << (i ? ", " : "") << "{\"left\": " << quote(v.files.left_path) << ", \"right\": " << quote(v.files.right_path)
        << ", \"used\": " << (v.used ? "true" : "false");
    if (v.used) {
      out << ", \"left_rms_px\": " << v.left_rms_px << ", \"right_rms_px\": " << v.right_rms_px
          << ", \"epipolar_rms_px\": " << v.epipolar_rms_px;
    } else {
      out << ", \"rejected_because\": " << quote(v.rejected_because);
    }
    out << "}";
  }
  out << "]}\n";
  return out.str();
}

}  // namespace rover
