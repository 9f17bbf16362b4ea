#include "rover_server/behaviors/command_factory.h"

#include <cmath>
#include <cstdio>

#include <google/protobuf/descriptor.h>

#include "rover_server/behaviors/arm_behaviors.h"
#include "rover_server/behaviors/drive_behaviors.h"
#include "rover_server/behaviors/look_behavior.h"
#include "rover_server/behaviors/navigation_behaviors.h"
#include "rover_server/behaviors/segment_behavior.h"

namespace rover {
namespace {

BehaviorOrRejection Reject(proto::Reason reason, std::string message) {
  return {nullptr, reason, std::move(message)};
}

std::string RangeMessage(const char* what, double value, double limit, const char* unit) {
  char text[200];
  std::snprintf(text, sizeof(text), "%s %g %s is out of range: must be non-zero, finite and within +/-%g %s",
                what, value, unit, limit, unit);
  return text;
}

}  // namespace

std::string CommandName(const proto::Command& command) {
  const auto* oneof = proto::Command::descriptor()->FindOneofByName("kind");
  const auto* field = command.GetReflection()->GetOneofFieldDescriptor(command, oneof);
  return field ? field->name() : "unknown";
}

BehaviorOrRejection MakeBehavior(const proto::Command& command, const proto::DriveOptions& drive, ArmServices* arm,
                                 const NavigationSetup* navigation) {
  switch (command.kind_case()) {
    case proto::Command::kDriveForward: {
      const double d = command.drive_forward().distance_m();
      if (!std::isfinite(d) || d == 0.0 || std::abs(d) > drive.max_distance_m()) {
        return Reject(proto::REASON_OUT_OF_RANGE,
                      RangeMessage("distance", d, drive.max_distance_m(), "m"));
      }
      return {std::make_unique<DriveDistanceBehavior>(d, drive), proto::REASON_NONE, ""};
    }
    case proto::Command::kRotate: {
      const double a = command.rotate().angle_deg();
      if (!std::isfinite(a) || a == 0.0 || std::abs(a) > drive.max_rotation_deg()) {
        return Reject(proto::REASON_OUT_OF_RANGE,
                      RangeMessage("angle", a, drive.max_rotation_deg(), "deg"));
      }
      return {std::make_unique<RotateBehavior>(a, drive), proto::REASON_NONE, ""};
    }
    case proto::Command::kHomeArm:
    case proto::Command::kDesignateSample:
    case proto::Command::kAcquireSample:
    case proto::Command::kImageSample:
    case proto::Command::kAbradeSample:
    case proto::Command::kDeployInstrument:
    case proto::Command::kDigTrench:
      return MakeArmBehavior(command, arm);
    case proto::Command::kLook:
      return {std::make_unique<LookBehavior>(), proto::REASON_NONE, ""};
    case proto::Command::kSegment:
      return {std::make_unique<SegmentBehavior>(arm, !command.segment().skip_stage_images()), proto::REASON_NONE, ""};
    case proto::Command::kGoto:
    case proto::Command::kRoam:
      if (!navigation) return Reject(proto::REASON_INTERNAL, "navigation is not configured on this server");
      return MakeNavigationBehavior(command, *navigation);
    case proto::Command::KIND_NOT_SET:
      return Reject(proto::REASON_UNKNOWN_COMMAND,
                    "command kind not recognized by this server (empty, or from a newer protocol)");
    default:
      return Reject(proto::REASON_UNKNOWN_COMMAND,
                    "command '" + CommandName(command) + "' is not a rover behavior");
  }
}

}  // namespace rover
