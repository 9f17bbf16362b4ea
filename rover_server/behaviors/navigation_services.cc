#include "rover_server/behaviors/navigation_services.h"

#include <cmath>
#include <cstdio>

namespace rover {

proto::YardOutline YardBounds::ToProto() const {
  proto::YardOutline out;
  out.set_size_x_m(size_x_m);
  out.set_size_y_m(size_y_m);
  out.set_name(name);
  for (const auto& [x, y] : {std::pair{0.0, 0.0}, std::pair{size_x_m, 0.0}, std::pair{size_x_m, size_y_m},
                             std::pair{0.0, size_y_m}}) {
    proto::Point2D* p = out.add_outline();
    p->set_x_m(x);
    p->set_y_m(y);
  }
  return out;
}

void NavigationServices::SetYard(const YardBounds& yard) {
  std::lock_guard<std::mutex> lock(mutex_);
  yard_ = yard;
}

StatusOr<std::uint32_t> NavigationServices::AddOperatorObstacle(double x_m, double y_m, double radius_m) {
  char text[200];
  if (!std::isfinite(x_m) || !std::isfinite(y_m) || !std::isfinite(radius_m)) {
    return Status::Error("the obstacle's centre and radius must be finite numbers");
  }
  if (radius_m <= 0.0 || radius_m > kMaxObstacleRadiusM) {
    std::snprintf(text, sizeof(text), "radius %g m is out of range: must be in (0, %g] m", radius_m,
                  kMaxObstacleRadiusM);
    return Status::Error(text);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (!yard_.Contains(x_m, y_m)) {
    std::snprintf(text, sizeof(text), "centre (%g, %g) m is outside the yard [0, %g] x [0, %g] m", x_m, y_m,
                  yard_.size_x_m, yard_.size_y_m);
    return Status::Error(text);
  }
  if (operator_obstacles_.size() >= kMaxOperatorObstacles) {
    return Status::Error("already " + std::to_string(kMaxOperatorObstacles) +
                         " obstacles designated: clear some first");
  }
  proto::NavObstacle o;
  o.set_id(next_id_++);
  o.set_source(proto::OBSTACLE_SOURCE_OPERATOR);
  o.mutable_center()->set_x_m(x_m);
  o.mutable_center()->set_y_m(y_m);
  o.set_radius_m(radius_m);
  o.set_semi_major_m(radius_m);
  o.set_semi_minor_m(radius_m);
  operator_obstacles_.push_back(o);
  if (!routine_running_) *status_.mutable_obstacles() = {operator_obstacles_.begin(), operator_obstacles_.end()};
  return o.id();
}

std::size_t NavigationServices::ClearOperatorObstacles() {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::size_t n = operator_obstacles_.size();
  operator_obstacles_.clear();
  if (!routine_running_) status_.clear_obstacles();
  return n;
}

std::vector<proto::NavObstacle> NavigationServices::OperatorObstacles() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return operator_obstacles_;
}

void NavigationServices::SetStatus(const proto::NavigationStatus& status) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_ = status;
  routine_running_ = true;
}

void NavigationServices::ClearRoutine() {
  std::lock_guard<std::mutex> lock(mutex_);
  routine_running_ = false;
  status_.set_routine("");
  status_.clear_goal();
  status_.set_step(0);
  status_.set_max_steps(0);
  // The maps' obstacles stay visible until the next routine replaces them; the operator's are current.
  auto* obstacles = status_.mutable_obstacles();
  for (int i = obstacles->size() - 1; i >= 0; --i) {
    if (obstacles->Get(i).source() == proto::OBSTACLE_SOURCE_OPERATOR) obstacles->DeleteSubrange(i, 1);
  }
  for (const proto::NavObstacle& o : operator_obstacles_) *status_.add_obstacles() = o;
}

proto::NavigationStatus NavigationServices::Status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

ObstacleCommandOutcome HandleObstacleCommand(const proto::ObstacleCommand& command, NavigationServices& services) {
  ObstacleCommandOutcome out;
  out.result.set_routine("obstacle");
  switch (command.action_case()) {
    case proto::ObstacleCommand::kAdd: {
      const auto& add = command.add();
      StatusOr<std::uint32_t> id = services.AddOperatorObstacle(add.x_m(), add.y_m(), add.radius_m());
      if (!id.ok()) {
        out.accepted = false;
        out.reason = proto::REASON_OUT_OF_RANGE;
        out.message = id.status().message();
        return out;
      }
      char text[160];
      std::snprintf(text, sizeof(text), "obstacle %u at (%.3f, %.3f) m, radius %.3f m", *id, add.x_m(), add.y_m(),
                    add.radius_m());
      out.message = text;
      break;
    }
    case proto::ObstacleCommand::kClear:
      out.message = "cleared " + std::to_string(services.ClearOperatorObstacles()) + " obstacle(s)";
      break;
    case proto::ObstacleCommand::kList:
      out.message = std::to_string(services.OperatorObstacles().size()) + " obstacle(s) designated";
      break;
    case proto::ObstacleCommand::ACTION_NOT_SET:
      out.accepted = false;
      out.reason = proto::REASON_OUT_OF_RANGE;
      out.message = "obstacle needs an action: add X Y RADIUS, clear or list";
      return out;
  }
  for (const proto::NavObstacle& o : services.OperatorObstacles()) *out.result.add_obstacles() = o;
  return out;
}

}  // namespace rover
