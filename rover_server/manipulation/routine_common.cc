#include "rover_server/manipulation/routine_common.h"

#include <optional>
#include <vector>

#include <cmath>
#include <cstdio>

#include <Eigen/SVD>
#include <opencv2/imgproc.hpp>

namespace rover::routine_internal {

std::string Format(const char* format, double a, double b, double c, double d) {
  char text[320];
  std::snprintf(text, sizeof(text), format, a, b, c, d);
  return text;
}


ArmStatus CheckPoint(const ArmController& arm, const Eigen::Vector3d& p, const char* what) {
  if (!p.allFinite()) return ArmStatus::Error(ArmErrorKind::kRefused, std::string(what) + " is not a finite point");
  if (std::abs(p.x()) > 3.0 || std::abs(p.y()) > 3.0 || p.z() < -0.5 || p.z() > 1.0) {
    return ArmStatus::Error(ArmErrorKind::kRefused,
                            std::string(what) + Format(" (%.3f, %.3f, %.3f) m is outside the rover's surroundings", p.x(), p.y(), p.z()));
  }
  const auto& b = arm.options().body();
  if (p.x() < b.front_x_m() + b.margin_m() && std::abs(p.y()) < b.half_width_m() + b.margin_m() && p.x() > -1.0) {
    return ArmStatus::Error(ArmErrorKind::kRefused,
                            std::string(what) + Format(" (%.3f, %.3f, %.3f) m is under the rover's body (its front is at x = %.3f m)",
                                                       p.x(), p.y(), p.z(), b.front_x_m()));
  }
  return ArmStatus::Ok();
}

double DiameterOrNominal(const ArmController& arm, const RoutineTarget& target) {
  return target.size_m > 0.0 ? target.size_m : arm.options().acquire().nominal_sample_diameter_m();
}

Eigen::Vector3d CentreEstimate(const ArmController& arm, const RoutineTarget& target) {
  // The cameras sit at the front of the body on its centre line.
  const Eigen::Vector2d camera(arm.options().body().front_x_m(), 0.0);
  Eigen::Vector2d sight = target.p_rover_m.head<2>() - camera;
  if (sight.norm() < 1e-6) return target.p_rover_m;
  sight.normalize();
  const double shift = 0.7 * 0.5 * DiameterOrNominal(arm, target);
  Eigen::Vector3d c = target.p_rover_m;
  c.head<2>() += shift * sight;
  return c;
}

RoutineScope::RoutineScope(ArmController& arm, const std::string& name, const RoutineControl& control)
    : arm_(arm), name_(name), control_(control), start_s_(arm.devices().clock->NowS()) {
  arm_.ResetPeakStrain();
  arm_.SetActivity(name_, "starting");
  control_.Progress(0.0);
}

RoutineScope::~RoutineScope() { arm_.SetActivity("", ""); }

void RoutineScope::Phase(const std::string& phase, double progress) {
  arm_.SetActivity(name_, phase);
  control_.Progress(progress);
}

RoutineOutcome RoutineScope::Finish(ArmStatus status, proto::ArmRoutineResult result, ArmTool tool) {
  if (!status.ok() && status.kind != ArmErrorKind::kStopped && status.kind != ArmErrorKind::kRefused &&
      status.kind != ArmErrorKind::kUnreachable && arm_.homed()) {
    arm_.SetActivity(name_, "retreating");
    Retreat(arm_, tool, 0.05);
  }
  RoutineOutcome out;
  out.status = std::move(status);
  out.result = std::move(result);
  out.result.set_routine(name_);
  out.result.set_duration_s(arm_.devices().clock->NowS() - start_s_);
  out.result.set_peak_microstrain(arm_.peak_microstrain());
  return out;
}

void Retreat(ArmController& arm, ArmTool tool, double height_m) {
  const RoutineControl none;
  const ToolPose now = arm.ToolInRover(tool);
  const MicroArmJoints q = arm.JointsRad();
  for (double h = height_m; h > 0.004; h *= 0.5) {
    StatusOr<MicroArmJoints> up = arm.Solve(tool, now.position_m + Eigen::Vector3d(0, 0, h), now.pointing, q[4]);
    if (!up.ok()) continue;
    const ArmStatus s = arm.MoveJoints(*up, none);
    if (s.ok() || s.kind == ArmErrorKind::kStrain) break;
  }
  (void)arm.Stow(none);
}

namespace {

// Rock pixels: the yard's rocks are greyer than its red soil (blue over red of ~0.8 against
// ~0.55); the component under the image centre, else the largest. Centroid in pixels.
std::optional<Eigen::Vector2d> RockCentroid(const cv::Mat& bgr, bool* centre_is_rock) {
  cv::Mat mask(bgr.rows, bgr.cols, CV_8UC1);
  for (int r = 0; r < bgr.rows; ++r) {
    for (int c = 0; c < bgr.cols; ++c) {
      const cv::Vec3b& px = bgr.at<cv::Vec3b>(r, c);
      mask.at<std::uint8_t>(r, c) = px[2] > 8 && px[0] > 0.675 * px[2] ? 255 : 0;
    }
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8);
  const int centre_label = labels.at<int>(bgr.rows / 2, bgr.cols / 2);
  *centre_is_rock = centre_label > 0;
  int best = centre_label;
  if (best <= 0) {
    for (int i = 1; i < n; ++i) {
      if (best <= 0 || stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) best = i;
    }
  }
  // A few noisy pixels are not a rock.
  if (best <= 0 || stats.at<int>(best, cv::CC_STAT_AREA) < 20) return std::nullopt;
  return Eigen::Vector2d(centroids.at<double>(best, 0), centroids.at<double>(best, 1));
}

}  // namespace

StatusOr<RockSighting> CentreOnRock(ArmController& arm, const Eigen::Vector3d& guess, double z_m, double lens_height_m,
                                    int passes, const RoutineControl& control) {
  constexpr ArmTool kCamera = ArmTool::kMicroCamera;
  ArmInterface* hw = arm.devices().arm;
  Eigen::Vector3d lens(guess.x(), guess.y(), z_m + lens_height_m);
  // One working direction for the whole search, good for views 2 cm about the first.
  std::vector<Eigen::Vector3d> views = {lens};
  for (const Eigen::Vector3d& d : {Eigen::Vector3d(0.02, 0, 0), Eigen::Vector3d(-0.02, 0, 0), Eigen::Vector3d(0, 0.02, 0),
                                   Eigen::Vector3d(0, -0.02, 0)}) {
    views.push_back(lens + d);
  }
  StatusOr<Eigen::Vector3d> pointing = arm.DownwardPointing(kCamera, views, 0.0);
  if (!pointing.ok()) pointing = arm.DownwardPointing(kCamera, {lens}, 0.0);
  if (!pointing.ok()) return pointing.status();
  const Eigen::Vector3d n = *pointing;
  bool first = true;
  auto look = [&](const Eigen::Vector3d& at, cv::Mat* image) -> Status {
    StatusOr<MicroArmJoints> q = arm.Solve(kCamera, at, n, 0.0);
    if (!q.ok()) return q.status();
    arm.SetTool(kCamera);
    // The first look comes from wherever the arm is (stowed): by way of the transit height.
    const ArmStatus s = first ? arm.Transit(*q, 0.03, control) : arm.MoveJoints(*q, control);
    first = false;
    if (!s.ok()) return Status::Error(s.message);
    StatusOr<cv::Mat> shot = hw->CaptureMicroImage();
    if (!shot.ok()) return shot.status();
    *image = *shot;
    return Status::Ok();
  };
  // Where the central ray meets height z_m.
  auto ray_at = [&](const Eigen::Vector3d& l) -> Eigen::Vector3d {
    const double t = (l.z() - z_m) / std::max(1e-6, -n.z());
    return l + t * n;
  };
  RockSighting out;
  if (Status s = look(lens, &out.image); !s.ok()) return s;
  bool centre_rock = false;
  std::optional<Eigen::Vector2d> c0 = RockCentroid(out.image, &centre_rock);
  // Not in the 4 cm field: look around it once, a field's width to each side.
  const Eigen::Vector2d around[] = {{0.015, 0}, {-0.015, 0}, {0, 0.015}, {0, -0.015}};
  for (int k = 0; k < 4 && !c0; ++k) {
    Eigen::Vector3d next = lens;
    next.head<2>() += around[k];
    if (!arm.Solve(kCamera, next, n, 0.0).ok()) continue;
    if (Status s = look(next, &out.image); !s.ok()) return s;
    c0 = RockCentroid(out.image, &centre_rock);
    if (c0) lens = next;
  }
  if (!c0) return Status::Error("no rock in the micro-camera's view");
  // How the rock moves in the image when the end effector moves: two small test moves.
  constexpr double kProbeM = 0.004;
  Eigen::Matrix2d image_per_m;
  for (int axis = 0; axis < 2; ++axis) {
    cv::Mat probe;
    Eigen::Vector3d moved = lens;
    moved[axis] += kProbeM;
    if (Status s = look(moved, &probe); !s.ok()) return s;
    bool unused = false;
    const std::optional<Eigen::Vector2d> c = RockCentroid(probe, &unused);
    if (!c) return Status::Error("the rock left the micro-camera's view during its test move");
    image_per_m.col(axis) = (*c - *c0) / kProbeM;
  }
  if (std::abs(image_per_m.determinant()) < 1e3) return Status::Error("the close-up does not move with the camera");
  // The test moves give the image's orientation; its scale is the camera's own (pixels over its
  // field of view), which a rock cut off at the image's edge would make the test moves
  // underestimate. The nearest rotation (or reflection) to the measured map, at that scale.
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(image_per_m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  image_per_m = (out.image.cols / arm.options().image().field_m()) * (svd.matrixU() * svd.matrixV().transpose());
  const Eigen::Vector2d middle(0.5 * (out.image.cols - 1), 0.5 * (out.image.rows - 1));
  Eigen::Vector2d c = *c0;
  for (int pass = 0; pass < std::max(1, passes); ++pass) {
    const Eigen::Vector2d step = image_per_m.inverse() * (middle - c);
    if (step.norm() > 0.03) return Status::Error("the rock's centre is more than 3 cm away: not the rock designated");
    Eigen::Vector3d next_lens = lens;
    next_lens.head<2>() += step;
    // At the edge of the workspace the last view is as centred as it gets.
    if (!arm.Solve(kCamera, next_lens, n, 0.0).ok()) break;
    cv::Mat next_image;
    if (Status s = look(next_lens, &next_image); !s.ok()) return s;
    bool next_centre_rock = false;
    std::optional<Eigen::Vector2d> next = RockCentroid(next_image, &next_centre_rock);
    if (!next) break;  // keep the last view that had the rock
    lens = next_lens;
    out.image = next_image;
    centre_rock = next_centre_rock;
    c = *next;
    if ((c - middle).norm() < 2.0) break;
  }
  out.on_rock = centre_rock;
  out.centre = ray_at(lens);
  return out;
}

ArmStatus EnsureHomed(ArmController& arm, const RoutineControl& control) {
  if (arm.homed()) return ArmStatus::Ok();
  RoutineControl quiet;
  quiet.cancelled = control.cancelled;
  return arm.Home(quiet);
}

}  // namespace rover::routine_internal
