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
  // Room around the first view to look about and centre on the rock.
  const Eigen::Vector3d lens = LensAt(arm, target);
  std::vector<Eigen::Vector3d> views = {lens};
  for (const Eigen::Vector3d& d : {Eigen::Vector3d(0.02, 0, 0), Eigen::Vector3d(-0.02, 0, 0), Eigen::Vector3d(0, 0.02, 0),
                                  Eigen::Vector3d(0, -0.02, 0)}) {
    views.push_back(lens + d);
  }
  if (StatusOr<Eigen::Vector3d> n = arm.DownwardPointing(ArmTool::kMicroCamera, views, 0.0); !n.ok()) {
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
  StatusOr<cv::Mat> image = Status::Error("no image");
  const auto& o = arm.options().image();
  if (o.recentre_passes() > 0) {
    // Centre the close-up on the rock itself: the stereo fix is good to a centimetre or so, a
    // small pebble's top is not much bigger.
    StatusOr<RockSighting> sighting = CentreOnRock(arm, CentreEstimate(arm, target), target.p_rover_m.z(), o.standoff_m(),
                                                   static_cast<int>(o.recentre_passes()), control);
    if (control.Cancelled()) return fail(ArmStatus::Error(ArmErrorKind::kStopped, "stopped"));
    if (!sighting.ok()) return fail(ArmStatus::Error(ArmErrorKind::kFailed, "close-up: " + sighting.status().message()));
    image = sighting->image;
    *result.mutable_target_rover_m() = ToPoint(sighting->centre);
  } else {
    if (ArmStatus s = arm.Transit(*q, 0.03, control); !s.ok()) return fail(s);
    scope.Phase("imaging", 0.6);
    image = arm.devices().arm->CaptureMicroImage();
  }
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
