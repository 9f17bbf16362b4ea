#pragma once

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "common/status/status.h"
#include "proto/navigation.pb.h"
#include "proto/session.pb.h"

namespace rover {

// The yard the rover works in, world frame: [0, size_x_m] x [0, size_y_m].
struct YardBounds {
  double size_x_m = 6.0;
  double size_y_m = 6.0;
  std::string name;
  bool Contains(double x_m, double y_m, double margin_m = 0.0) const {
    return x_m >= margin_m && y_m >= margin_m && x_m <= size_x_m - margin_m && y_m <= size_y_m - margin_m;
  }
  proto::YardOutline ToProto() const;
};

// What the navigation routines share with the server: the yard, the operator's obstacles (kept
// on the server, so every console and script sees the same ones and a routine already running
// plans around one added on the way) and what the navigator is doing now, for telemetry.
// Thread-safe: the server's sessions edit the obstacles while the command thread reads them.
class NavigationServices {
 public:
  static constexpr std::size_t kMaxOperatorObstacles = 200;
  static constexpr double kMaxObstacleRadiusM = 3.0;

  explicit NavigationServices(YardBounds yard = {}) : yard_(yard) {}

  const YardBounds& yard() const { return yard_; }
  void SetYard(const YardBounds& yard);

  // Validated at the boundary: a finite centre inside the yard, a radius in (0, 3] m, at most
  // kMaxOperatorObstacles. Overlapping obstacles are accepted (the planner merges them). Returns
  // the new obstacle's id.
  StatusOr<std::uint32_t> AddOperatorObstacle(double x_m, double y_m, double radius_m);
  std::size_t ClearOperatorObstacles();
  std::vector<proto::NavObstacle> OperatorObstacles() const;

  // The routine's view for telemetry; the obstacles in it are replaced by the routine's own list
  // (operator and map) while one runs.
  void SetStatus(const proto::NavigationStatus& status);
  void ClearRoutine();  // the routine ended: keep the obstacles, forget the goal
  proto::NavigationStatus Status() const;

 private:
  mutable std::mutex mutex_;
  YardBounds yard_;
  std::vector<proto::NavObstacle> operator_obstacles_;
  std::uint32_t next_id_ = 1;
  proto::NavigationStatus status_;
  bool routine_running_ = false;
};

// Handles an obstacle command at once (it changes what the planner sees, not the rover): the
// final ack's result lists the operator's obstacles. Rejections carry REASON_OUT_OF_RANGE.
struct ObstacleCommandOutcome {
  bool accepted = true;
  proto::Reason reason = proto::REASON_NONE;
  std::string message;
  proto::NavigationResult result;
};
ObstacleCommandOutcome HandleObstacleCommand(const proto::ObstacleCommand& command, NavigationServices& services);

}  // namespace rover
