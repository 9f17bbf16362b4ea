#include "rover_server/behaviors/look_behavior.h"

#include <cstdio>

#include "rover_server/behaviors/perception_service.h"

namespace rover {

Outcome LookBehavior::Run(BehaviorContext& context) {
  if (!context.perception) {
    return Outcome::Failed(proto::REASON_HARDWARE_FAULT, "no calibrated stereo cameras: perception is not configured");
  }
  context.report_progress(0.0);
  auto result = context.perception->Look(*context.hardware, *context.state, context.publisher);
  if (!result.ok()) return Outcome::Failed(proto::REASON_HARDWARE_FAULT, result.status().message());
  char text[160];
  std::snprintf(text, sizeof(text), "frame %llu: %zu points in %.1f ms",
                static_cast<unsigned long long>(result->frame_id), result->map->points.size(),
                result->map->times.total_ms);
  return Outcome::Completed(text);
}

std::string LookAfterMotion(BehaviorContext& context) {
  if (!context.perception || !context.perception->options().look_after_motion()) return "";
  auto result = context.perception->Look(*context.hardware, *context.state, context.publisher);
  return result.ok() ? "" : " (look failed: " + result.status().message() + ")";
}

}  // namespace rover
