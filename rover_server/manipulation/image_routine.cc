// Micro-camera close-up imaging (thesis 3.6, 4.7).
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "rover_server/manipulation/routine_common.h"
#include "rover_server/manipulation/routines.h"

namespace rover {
namespace {

using namespace routine_internal;

Eigen::Vector3d LensAt(const ArmController& arm, const RoutineTarget& target) {
  const Eigen::Vector3d c = CentreEstimate(arm, target);
  return {c.x(), c.y(), target.p_rover_m.z() + arm.options().image().standoff_m()};
}

}  // namespace

ArmStatus CheckImage(const ArmController& arm, const RoutineTarget& target) {
  if (ArmStatus s = CheckPoint(arm, target.p_rover_m, "the sample"); !s.ok()) return s;
  if (StatusOr<Eigen::Vector3d> n = arm.DownwardPointing(ArmTool::kMicroCamera, {LensAt(arm, target)}, 0.0); !n.ok()) {
    return ArmStatus::Error(ArmErrorKind::kUnreachable, "cannot put the micro-camera over the sample: " + n.status().message());
  }
  return ArmStatus::Ok();
}

RoutineOutcome ImageSample(ArmController& arm, const RoutineTarget& target, const RoutineControl& control) {
  RoutineScope scope(arm, "image", control);
  constexpr ArmTool kCamera = ArmTool::kMicroCamera;
  proto::ArmRoutineResult result;
  result.set_sample_id(target.sample_id);
  *result.mutable_target_rover_m() = ToPoint(target.p_rover_m);
  auto fail = [&](ArmStatus status) { return scope.Finish(std::move(status), result, kCamera); };
  if (ArmStatus s = EnsureHomed(arm, control); !s.ok()) return fail(s);
  if (ArmStatus s = CheckImage(arm, target); !s.ok()) return fail(s);
  StatusOr<Eigen::Vector3d> n = arm.DownwardPointing(kCamera, {LensAt(arm, target)}, 0.0);
  if (!n.ok()) return fail(ArmStatus::Error(ArmErrorKind::kUnreachable, n.status().message()));
  StatusOr<MicroArmJoints> q = arm.Solve(kCamera, LensAt(arm, target), *n, 0.0);
  if (!q.ok()) return fail(ArmStatus::Error(ArmErrorKind::kUnreachable, q.status().message()));
  arm.SetTool(kCamera);
  scope.Phase("over the sample", 0.2);
  if (ArmStatus s = arm.Transit(*q, 0.03, control); !s.ok()) return fail(s);
  scope.Phase("imaging", 0.6);
  StatusOr<cv::Mat> image = arm.devices().arm->CaptureMicroImage();
  if (!image.ok()) return fail(ArmStatus::Error(ArmErrorKind::kHardware, image.status().message()));
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", *image, png)) return fail(ArmStatus::Error(ArmErrorKind::kHardware, "cannot encode the close-up"));
  result.set_micro_image_png(png.data(), png.size());
  scope.Phase("stowing", 0.8);
  if (ArmStatus s = arm.Stow(control); !s.ok()) return fail(s);
  RoutineOutcome out = scope.Finish(ArmStatus::Ok(), result, kCamera);
  out.micro_image = *image;
  return out;
}

}  // namespace rover
