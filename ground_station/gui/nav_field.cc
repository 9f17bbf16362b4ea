#include "ground_station/gui/nav_field.h"

#include <cmath>

#include <Eigen/Core>

#include "rover_server/planning/flow_navigator.h"
#include "rover_server/planning/planning_options.h"

namespace rover::gui {
namespace {
constexpr double kStepM = 0.04;
constexpr double kMaxLengthM = 8.0;
constexpr int kSeedsEachSide = 5;
constexpr double kSeedSpacingM = 0.3;

std::vector<QPointF> ToQt(const std::vector<Eigen::Vector2d>& line) {
  std::vector<QPointF> out;
  out.reserve(line.size());
  for (const auto& p : line) out.emplace_back(p.x(), p.y());
  return out;
}
}  // namespace

NavField ComputeNavField(const proto::NavigationStatus& status, const proto::YardOutline& yard_outline, const Pose2& rover) {
  NavField out;
  if (!status.has_goal() || !rover.IsFinite()) return out;
  const proto::PlanningOptions options = status.planner() == "thesis" ? ThesisPlanningOptions() : DefaultPlanningOptions();
  StatusOr<FlowNavigator> made = FlowNavigator::Create(options.flow(), options.rover());
  if (!made.ok()) return out;
  FlowNavigator navigator = std::move(made).value();
  const Eigen::Vector2d goal(status.goal().x_m(), status.goal().y_m());
  if (!goal.allFinite()) return out;
  navigator.SetGoal(goal, status.tolerance_m());
  Yard yard;
  if (yard_outline.size_x_m() > 0 && yard_outline.size_y_m() > 0) {
    yard.max_x_m = yard_outline.size_x_m();
    yard.max_y_m = yard_outline.size_y_m();
  }
  navigator.SetYard(yard);
  std::vector<Obstacle> obstacles;
  for (const proto::NavObstacle& o : status.obstacles()) {
    const Eigen::Vector2d c(o.center().x_m(), o.center().y_m());
    const Obstacle::Source source = o.source() == proto::OBSTACLE_SOURCE_MAP ? Obstacle::Source::kMap : Obstacle::Source::kOperator;
    Obstacle body = o.semi_major_m() > 0 && o.semi_minor_m() > 0 && o.semi_major_m() != o.semi_minor_m()
                        ? Obstacle::Ellipse(c, o.semi_major_m(), o.semi_minor_m(), o.orientation_rad(), o.id(), source)
                        : Obstacle::Circle(c, o.radius_m(), o.id(), source);
    if (body.IsValid()) obstacles.push_back(body);
  }
  navigator.SetObstacles(std::move(obstacles));
  if (!navigator.CheckGoal().ok()) return out;
  // A decision builds the field as the rover's would from this pose.
  (void)navigator.Decide(rover, Eigen::Matrix3d::Zero());
  const PotentialFlow& field = navigator.field();
  // Arrived (or refused) before building it: no field round this goal to draw.
  if ((field.goal_m() - goal).norm() > 1e-9) return out;
  for (const Obstacle& b : field.bodies()) out.boundaries.push_back(ToQt(b.Outline(48)));
  // Seeds on a line across the way to the goal through the rover, and the rover itself.
  const Eigen::Vector2d p(rover.x_m, rover.y_m);
  Eigen::Vector2d to_goal = goal - p;
  if (to_goal.norm() < 1e-6) return out;
  to_goal.normalize();
  const Eigen::Vector2d across(-to_goal.y(), to_goal.x());
  for (int k = -kSeedsEachSide; k <= kSeedsEachSide; ++k) {
    const Eigen::Vector2d seed = p + across * (k * kSeedSpacingM);
    if (field.BodyContaining(seed) >= 0 || !yard.Contains(seed)) continue;
    std::vector<Eigen::Vector2d> line = field.Streamline(seed, kStepM, kMaxLengthM);
    if (line.size() >= 2) out.streamlines.push_back(ToQt(line));
  }
  return out;
}

}  // namespace rover::gui
