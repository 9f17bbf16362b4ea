// The console's navigation views against a loopback server: the yard drawn at the size the
// Welcome tells, an obstacle designated by a click on the map, a goal clicked and Go pressed, the
// streamlines the console computes round the rover with the rover's planning library while the
// goto runs, the rocks the world map found, and the rover's track round the obstacle to the goal.
// Every wait bounded. Saves the screenshot of docs/navigation.md.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>

#include <QApplication>
#include <QMouseEvent>
#include <QSurfaceFormat>
#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>

#include "ground_station/gui/link_bridge.h"
#include "ground_station/gui/main_window.h"
#include "ground_station/gui/map_view.h"
#include "ground_station/gui/nav_field.h"
#include "ground_station/gui/nav_panel.h"
#include "ground_station/gui/routines_panel.h"
#include "tests/support/loopback_server.h"
#include "tests/support/test_pki.h"

namespace rover {
namespace {

bool ProcessUntil(const std::function<bool()>& condition, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    QApplication::processEvents(QEventLoop::AllEvents, 20);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

void Click(QWidget* widget, const QPointF& at) {
  QMouseEvent press(QEvent::MouseButtonPress, at, Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
  QMouseEvent release(QEvent::MouseButtonRelease, at, Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(widget, &press);
  QApplication::sendEvent(widget, &release);
}

TEST(NavFieldTest, StreamlinesGoRoundTheObstacleTowardsTheGoal) {
  proto::NavigationStatus status;
  status.set_routine("goto");
  status.mutable_goal()->set_x_m(4.0);
  status.mutable_goal()->set_y_m(2.0);
  proto::NavObstacle* o = status.add_obstacles();
  o->mutable_center()->set_x_m(2.5);
  o->mutable_center()->set_y_m(2.0);
  o->set_radius_m(0.3);
  proto::YardOutline yard;
  yard.set_size_x_m(5.0);
  yard.set_size_y_m(4.0);
  const gui::NavField field = gui::ComputeNavField(status, yard, Pose2{1.0, 2.0, 0.0});
  ASSERT_GE(field.streamlines.size(), 5u);
  ASSERT_FALSE(field.boundaries.empty());
  int past = 0;
  for (const auto& line : field.streamlines) {
    for (const QPointF& p : line) EXPECT_GT(std::hypot(p.x() - 2.5, p.y() - 2.0), 0.3) << "a streamline enters the obstacle";
    past += line.back().x() > 2.8;
  }
  EXPECT_GE(past, 3) << "too few streamlines get past the obstacle";
  // At the goal (within its tolerance), no field; no goal, no field.
  status.set_tolerance_m(0.3);
  EXPECT_TRUE(gui::ComputeNavField(status, yard, Pose2{3.9, 2.0, 0.0}).streamlines.empty());
  status.clear_goal();
  EXPECT_TRUE(gui::ComputeNavField(status, yard, Pose2{1.0, 2.0, 0.0}).streamlines.empty());
}

// A 5 x 4.5 m yard, the rover at (0.5, 2.0) facing east, a rock to the side of its way.
std::string NavYard() {
  const std::string path = ::testing::TempDir() + "/console_nav.textproto";
  std::ofstream out(path);
  out << "name: \"console_nav\"\nsize_x_m: 5\nsize_y_m: 4.5\nbase_softness: 0.3\nstart_x_m: 0.5\nstart_y_m: 2.0\n"
      << "sun { azimuth_deg: 140 elevation_deg: 50 }\n"
      << "rocks { id: 7 x_m: 1.7 y_m: 2.65 radius_x_m: 0.12 radius_y_m: 0.1 radius_z_m: 0.09 embed_m: 0.01 }\n";
  return path;
}

TEST(NavigationViewTest, GoesRoundADesignatedObstacleToAClickedGoal) {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_sim()->set_world_file(NavYard());
  testing::LoopbackServer server(config);
  // The yard of the world file, as rover_server's main tells its server.
  server.server().SetYard({5.0, 4.5, "console_nav"});
  gui::MainWindow window("127.0.0.1", server.port());
  window.resize(1560, 1080);
  window.show();
  ASSERT_TRUE(ProcessUntil([&] { return window.link()->IsCommander(); }, 10.0));
  gui::MapView* map = window.map_view();
  // The yard as the Welcome tells it, not a default.
  ASSERT_TRUE(ProcessUntil([&] { return map->yard_size_x_m() == 5.0; }, 5.0));
  EXPECT_DOUBLE_EQ(map->yard_size_y_m(), 4.5);

  // An obstacle by a click in obstacle mode: the server lists it, the map draws it.
  map->SetClickMode(gui::MapView::ClickMode::kObstacle, 0.25);
  Click(map, map->ToWidget(2.0, 2.0));
  ASSERT_TRUE(ProcessUntil([&] { return map->obstacle_count() == 1; }, 10.0)) << "the obstacle did not reach the telemetry";
  EXPECT_FALSE(map->goal_m().has_value());  // the click was not a goal
  map->SetClickMode(gui::MapView::ClickMode::kGoal);

  // A goal beyond it and Go.
  EXPECT_FALSE(window.nav_panel()->go_enabled());
  Click(map, map->ToWidget(3.3, 2.0));
  ASSERT_TRUE(window.nav_panel()->go_enabled());
  const quint32 sequence = window.nav_panel()->Go();
  ASSERT_NE(sequence, 0u);
  // While it runs: the streamlines round the rover, the status line with its steps.
  ASSERT_TRUE(ProcessUntil([&] { return map->streamline_count() >= 3; }, 20.0)) << "no streamlines while the goto runs";
  // They flow to the goal, not to some other point.
  int to_goal = 0;
  for (const auto& line : map->streamlines()) to_goal += std::hypot(line.back().x() - 3.3, line.back().y() - 2.0) < 0.15;
  EXPECT_GE(to_goal, 3) << "the streamlines do not end at the goal";
  EXPECT_NE(window.nav_panel()->status_text().indexOf("goto"), -1) << window.nav_panel()->status_text().toStdString();
  std::vector<QPointF> track;
  QObject::connect(window.link(), &gui::LinkBridge::telemetryReceived,
                   [&](const proto::Telemetry& t) { track.emplace_back(t.estimate().x_m(), t.estimate().y_m()); });
  // The screenshot past the obstacle, the goto still running (streamlines and heading drawn).
  std::filesystem::create_directories(ROVER_SCREENSHOT_DIR);
  bool saved = false;
  ASSERT_TRUE(ProcessUntil([&] {
    if (!saved && !track.empty() && track.back().x() > 2.5 && map->streamline_count() > 0) {
      saved = window.grab().save(QString(ROVER_SCREENSHOT_DIR) + "/ground_station_navigation.png");
    }
    const QString s = window.routines()->StateOf(sequence);
    return s == "COMPLETED" || s == "FAILED" || s == "CANCELLED" || s == "REJECTED";
  }, 240.0)) << window.routines()->StateOf(sequence).toStdString();
  EXPECT_EQ(window.routines()->StateOf(sequence), "COMPLETED");
  ASSERT_FALSE(track.empty());
  EXPECT_LT(std::hypot(track.back().x() - 3.3, track.back().y() - 2.0), 0.35);
  for (const QPointF& p : track) EXPECT_GT(std::hypot(p.x() - 2.0, p.y() - 2.0), 0.25) << "the rover drove through the obstacle";
  // The looks on the way put the rock in the world map.
  EXPECT_GT(map->rock_cells(), 0u);
  EXPECT_TRUE(saved) << "no screenshot past the obstacle with the streamlines";
  EXPECT_TRUE(window.grab().save(QString(ROVER_SCREENSHOT_DIR) + "/ground_station_navigation_arrived.png"));
}

}  // namespace
}  // namespace rover
