#include "common/camera/stereo_rig.h"

#include <cmath>
#include <exception>
#include <fstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

namespace rover {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

cv::Mat ToCv(const Eigen::MatrixXd& m) {
  cv::Mat out;
  cv::eigen2cv(m, out);
  return out;
}

// OpenCV 4.6's YAML parser loops forever on some damaged document markers (a run of four dashes
// glued to a key, found by tests/fuzz's calibration_yaml harness), so the lines are read first:
// a line that begins with "---" must be the marker alone, as every YAML writer makes it.
Status CheckDocumentMarkers(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.rfind("---", 0) != 0) continue;
    if (line.find_first_not_of(" \t\r", 3) != std::string::npos) {
      return Status::Error(path + ": line " + std::to_string(number) +
                           ": a document marker '---' must stand alone on its line");
    }
  }
  return Status::Ok();
}

// OpenCV allocates the rows x cols an opencv-matrix node declares before it reads the data, so a
// damaged header could ask for gigabytes: the declared size is checked against the largest this
// file may hold first. Plain sequences are bounded by the file itself.
bool DeclaredSizeFits(const cv::FileNode& node, int max_elements) {
  if (!node.isMap()) return true;
  const cv::FileNode rows = node["rows"], cols = node["cols"];
  if (!rows.isInt() || !cols.isInt()) return false;
  const long long r = static_cast<int>(rows), c = static_cast<int>(cols);
  return r >= 1 && c >= 1 && r * c <= max_elements;
}

Status ReadMatrix(const cv::FileStorage& fs, const std::string& path, const char* key, int rows, int cols,
                  Eigen::MatrixXd* out) {
  const cv::FileNode node = fs[key];
  if (node.empty()) return Status::Error(path + ": missing key '" + key + "'");
  if (!DeclaredSizeFits(node, rows * cols)) {
    return Status::Error(path + ": key '" + key + "' must hold a " + std::to_string(rows) + "x" + std::to_string(cols) +
                         " matrix");
  }
  cv::Mat m;
  node >> m;
  if (m.empty()) return Status::Error(path + ": key '" + key + "' is not a matrix");
  if (m.total() != static_cast<std::size_t>(rows * cols) || m.channels() != 1) {
    return Status::Error(path + ": key '" + key + "' must hold a " + std::to_string(rows) + "x" + std::to_string(cols) +
                         " matrix");
  }
  m = m.reshape(1, rows);
  m.convertTo(m, CV_64F);
  cv::cv2eigen(m, *out);
  if (!out->allFinite()) return Status::Error(path + ": key '" + key + "' has non-finite entries");
  return Status::Ok();
}

StatusOr<DistortionCoefficients> ReadDistortion(const cv::FileStorage& fs, const std::string& path, const char* key) {
  const cv::FileNode node = fs[key];
  if (node.empty()) return Status::Error(path + ": missing key '" + key + "'");
  if (!DeclaredSizeFits(node, 14)) {
    return Status::Error(path + ": key '" + key + "' must hold 4, 5, 8, 12 or 14 coefficients");
  }
  cv::Mat m;
  node >> m;
  if (m.empty() || m.channels() != 1 || (m.rows != 1 && m.cols != 1)) {
    return Status::Error(path + ": key '" + key + "' must be a row or column of coefficients");
  }
  m.convertTo(m, CV_64F);
  m = m.reshape(1, 1);
  const int n = m.cols;
  if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14) {
    return Status::Error(path + ": key '" + key + "' must hold 4, 5, 8, 12 or 14 coefficients");
  }
  for (int i = 8; i < n; ++i) {
    if (m.at<double>(0, i) != 0.0) {
      return Status::Error(path + ": key '" + key +
                           "' uses OpenCV's thin-prism/tilt terms; only k1 k2 p1 p2 k3 (k4 k5 k6) are supported");
    }
  }
  DistortionCoefficients d;
  d.k1 = m.at<double>(0, 0);
  d.k2 = m.at<double>(0, 1);
  d.p1 = m.at<double>(0, 2);
  d.p2 = m.at<double>(0, 3);
  d.k3 = n >= 5 ? m.at<double>(0, 4) : 0.0;
  if (n >= 8) {
    d.k4 = m.at<double>(0, 5);
    d.k5 = m.at<double>(0, 6);
    d.k6 = m.at<double>(0, 7);
  }
  return d;
}

StatusOr<CameraModel> MakeCamera(const Eigen::MatrixXd& k, const DistortionCoefficients& d, int width, int height,
                                 const std::string& path, const char* key) {
  if (!(k(0, 0) > 0.0) || !(k(1, 1) > 0.0) || k(2, 2) != 1.0 || k(2, 0) != 0.0 || k(2, 1) != 0.0 || k(1, 0) != 0.0) {
    return Status::Error(path + ": key '" + key + "' is not a camera matrix [fx 0 cx; 0 fy cy; 0 0 1]");
  }
  if (std::abs(k(0, 1)) > 1e-9 * k(0, 0)) {
    return Status::Error(path + ": key '" + key + "' has skew, which the camera model does not support");
  }
  return CameraModel(width, height, k(0, 0), k(1, 1), k(0, 2), k(1, 2), d);
}

}  // namespace

cv::Mat OpenCvCameraMatrix(const CameraModel& camera) { return ToCv(camera.K()); }

cv::Mat OpenCvDistortion(const CameraModel& camera) {
  const DistortionCoefficients& d = camera.distortion();
  if (d.rational()) return (cv::Mat_<double>(1, 8) << d.k1, d.k2, d.p1, d.p2, d.k3, d.k4, d.k5, d.k6);
  return (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
}

Eigen::Isometry3d StereoRig::T_rightcam_leftcam() const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = R_right_left;
  t.translation() = T_right_left_m;
  return t;
}

Eigen::Matrix3d StereoRig::Essential() const { return Skew(T_right_left_m) * R_right_left; }

Eigen::Matrix3d StereoRig::Fundamental() const {
  return right.K().inverse().transpose() * Essential() * left.K().inverse();
}

StereoRig StereoRig::Scaled(double scale) const {
  StereoRig out = *this;
  out.left = left.Scaled(scale);
  out.right = right.Scaled(scale);
  return out;
}

Status WriteStereoRigYaml(const StereoRig& rig, const std::string& path,
                          const std::function<void(cv::FileStorage&)>& extra) {
  if (rig.left.width() != rig.right.width() || rig.left.height() != rig.right.height()) {
    return Status::Error("both cameras of a rig must have the same image size to be written as YAML");
  }
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) return Status::Error(path + ": cannot open for writing");
    fs << "image_width" << rig.left.width();
    fs << "image_height" << rig.left.height();
    fs << "M1" << OpenCvCameraMatrix(rig.left);
    fs << "D1" << OpenCvDistortion(rig.left);
    fs << "M2" << OpenCvCameraMatrix(rig.right);
    fs << "D2" << OpenCvDistortion(rig.right);
    fs << "R" << ToCv(rig.R_right_left);
    fs << "T" << ToCv(rig.T_right_left_m);
    fs << "E" << ToCv(rig.Essential());
    fs << "F" << ToCv(rig.Fundamental());
    fs << "T_rover_leftcam" << ToCv(rig.T_rover_leftcam.matrix());
    if (extra) extra(fs);
    fs.release();
  } catch (const std::exception& e) {
    return Status::Error(path + ": " + e.what());
  }
  return Status::Ok();
}

StatusOr<StereoRig> ReadStereoRigYaml(const std::string& path) {
  try {
    // Checked first so a missing file gets our sentence rather than OpenCV's log line.
    if (!std::ifstream(path).good()) return Status::Error(path + ": cannot open calibration file");
    if (Status s = CheckDocumentMarkers(path); !s.ok()) return s;
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) return Status::Error(path + ": not an OpenCV YAML/XML file");
    int size[2] = {0, 0};
    const char* size_keys[2] = {"image_width", "image_height"};
    for (int i = 0; i < 2; ++i) {
      const cv::FileNode node = fs[size_keys[i]];
      if (node.empty()) return Status::Error(path + ": missing key '" + size_keys[i] + "'");
      if (!node.isInt() || static_cast<int>(node) <= 0) {
        return Status::Error(path + ": key '" + size_keys[i] + "' must be a positive integer");
      }
      size[i] = static_cast<int>(node);
    }
    // Keys are checked in the order a reader of the file sees them.
    Eigen::MatrixXd m1, m2, r, t;
    if (Status s = ReadMatrix(fs, path, "M1", 3, 3, &m1); !s.ok()) return s;
    StatusOr<DistortionCoefficients> d1 = ReadDistortion(fs, path, "D1");
    if (!d1.ok()) return d1.status();
    if (Status s = ReadMatrix(fs, path, "M2", 3, 3, &m2); !s.ok()) return s;
    StatusOr<DistortionCoefficients> d2 = ReadDistortion(fs, path, "D2");
    if (!d2.ok()) return d2.status();
    if (Status s = ReadMatrix(fs, path, "R", 3, 3, &r); !s.ok()) return s;
    if (Status s = ReadMatrix(fs, path, "T", 3, 1, &t); !s.ok()) return s;
    StatusOr<CameraModel> left = MakeCamera(m1, *d1, size[0], size[1], path, "M1");
    if (!left.ok()) return left.status();
    StatusOr<CameraModel> right = MakeCamera(m2, *d2, size[0], size[1], path, "M2");
    if (!right.ok()) return right.status();
    const Eigen::Matrix3d rotation = r;
    if (!((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm() < 1e-6) ||
        !(rotation.determinant() > 0.0)) {
      return Status::Error(path + ": key 'R' is not a rotation matrix");
    }
    StereoRig rig;
    rig.left = *left;
    rig.right = *right;
    rig.R_right_left = rotation;
    rig.T_right_left_m = t;
    if (!fs["T_rover_leftcam"].empty()) {
      Eigen::MatrixXd mount;
      if (Status s = ReadMatrix(fs, path, "T_rover_leftcam", 4, 4, &mount); !s.ok()) return s;
      const Eigen::Matrix3d mount_rotation = mount.topLeftCorner<3, 3>();
      if (!((mount_rotation.transpose() * mount_rotation - Eigen::Matrix3d::Identity()).norm() < 1e-6)) {
        return Status::Error(path + ": key 'T_rover_leftcam' is not a rigid transform");
      }
      rig.T_rover_leftcam.matrix() = mount;
    }
    return rig;
  } catch (const std::exception& e) {
    return Status::Error(path + ": " + e.what());
  }
}

}  // namespace rover
