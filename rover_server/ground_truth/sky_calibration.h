#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/calibration.pb.h"
#include "proto/imagery.pb.h"

namespace rover {

// The sky camera's calibration (thesis 4.3): a 9 x 9 mat of white dots on black, laid on the
// floor at measured places, seen from the ceiling; polynomials map pixels <-> yard metres. The
// thesis's cubics are fitted for the wire and the console; a higher-degree fit (fine_degree) is
// what the ground truth reads, because across a 120 deg lens the cubics leave centimetres (up to
// 10 cm in the yard's corners; see docs/calibration.md).
//
// This is the ground-truth tool, outside the autonomy: nothing here is used to steer the rover.

// Defaults: the thesis's mat (9 x 9, 10 cm, 2 cm dots), camera 3.5 m up, degree 7, dots brighter
// than 35 DN over the black mat, dots more than 1.5 px from the fit dropped.
proto::SkyCalibrationOptions DefaultSkyCalibrationOptions();
Status ValidateSkyCalibrationOptions(const proto::SkyCalibrationOptions& options);

// One placement of the mat: the image it was seen in and where its centre and row direction lay.
struct MatPlacement {
  std::string image_path;
  Pose2 T_yard_mat;
};
// Reads "image x_m y_m yaw_deg" lines ('#' comments; image paths relative to the list's folder).
StatusOr<std::vector<MatPlacement>> ReadMatPlacements(const std::string& list_path);

// A dot seen at `pixel` whose yard position is known.
struct SkyDot {
  Eigen::Vector2d pixel;
  Eigen::Vector2d yard_m;
  int view = 0;
};

// Small bright blobs inside a dark surround (the mat's dots: the lit floor around the mat is one
// large region and is dropped), at their intensity-weighted centroids.
std::vector<Eigen::Vector2d> DetectMatDots(const cv::Mat& gray, double threshold_dn);

// Puts yard positions on each view's dots: walks the mat's lattice from its centre dot, with the
// lattice's orientation in the yard taken from a coarse affine map fitted to all views' dot
// centroids against their mats' centres (so at least 3 placements are needed). Views whose
// lattice cannot be walked are reported in `skipped` (their image paths with the reason).
StatusOr<std::vector<SkyDot>> AssociateMatDots(const std::vector<std::vector<Eigen::Vector2d>>& dots_per_view,
                                               const std::vector<MatPlacement>& placements,
                                               const proto::FloorMatGeometry& mat,
                                               std::vector<std::string>* skipped = nullptr);

// Fits the cubics and the fine model to the dots, dropping dots far from the fit.
StatusOr<proto::SkyCameraCalibration> FitSkyCalibration(const std::vector<SkyDot>& dots, int image_width,
                                                        int image_height, const proto::SkyCalibrationOptions& options);

// The whole procedure on images: read, detect, associate, fit. Errors name the file.
StatusOr<proto::SkyCameraCalibration> CalibrateSkyCamera(const std::vector<MatPlacement>& placements,
                                                         const proto::SkyCalibrationOptions& options,
                                                         std::vector<std::string>* skipped = nullptr);

// sum_k c_k a^i b^j over i + j <= degree in the order of proto::SkyCameraCalibration.
double EvaluatePolynomial(const google::protobuf::RepeatedField<double>& c, int degree, double a, double b);

// Through the fine model: the yard point of a pixel on a horizontal plane `height_m` above the
// floor (the rover's cross, 0.30 m), carried up from the floor along the ray to the lens, and
// back.
Eigen::Vector2d YardFromPixel(const proto::SkyCameraCalibration& c, const Eigen::Vector2d& pixel,
                              double height_m = 0.0);
Eigen::Vector2d PixelFromYard(const proto::SkyCameraCalibration& c, const Eigen::Vector2d& yard_m,
                              double height_m = 0.0);

// The text-format file (deploy/calibration/sim_sky.textproto); written to a temporary file and
// renamed. Reading checks every coefficient list's length; errors name the file and the field.
Status WriteSkyCalibration(const proto::SkyCameraCalibration& calibration, const std::string& path);
StatusOr<proto::SkyCameraCalibration> ReadSkyCalibration(const std::string& path);

// The console's message: the image (PNG) with the cubics (proto/imagery.proto SkyImage).
proto::SkyImage MakeSkyImage(const proto::SkyCameraCalibration& calibration, const cv::Mat& image,
                             double rover_time_s);

}  // namespace rover
