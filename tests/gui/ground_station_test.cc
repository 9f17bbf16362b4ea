// The console against a loopback server under Xvfb: it connects, shows the rover, takes a goal
// click, runs a command to completion, survives the server going away and reconnects by itself.
// Saves screenshots for people to look at.
#include <chrono>
#include <algorithm>
#include <filesystem>
#include <numeric>
#include <vector>
#include <thread>

#include <QApplication>
#include <QMouseEvent>
#include <QSurfaceFormat>
#include <QDoubleSpinBox>
#include <QTabWidget>
#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>

#include "ground_station/gui/connection_bar.h"
#include "ground_station/gui/event_log.h"
#include "ground_station/gui/link_bridge.h"
#include "ground_station/gui/main_window.h"
#include "ground_station/gui/replay_bar.h"
#include "rover_server/archive/archive_writer.h"
#include "common/framing/frame_codec.h"
#include "ground_station/gui/map_view.h"
#include "ground_station/gui/routines_panel.h"
#include "ground_station/gui/sky_view.h"
#include "ground_station/gui/stereo_view.h"
#include "ground_station/gui/terrain_view.h"
#include "tests/support/loopback_server.h"

namespace rover {
namespace {

using gui::MainWindow;
using testing::LoopbackServer;

// Runs the Qt event loop until `condition` holds, for at most timeout_s.
bool ProcessUntil(const std::function<bool()>& condition, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    QApplication::processEvents(QEventLoop::AllEvents, 20);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

void Pump(double seconds) {
  ProcessUntil([] { return false; }, seconds);
}

std::string Screenshot(QWidget& widget, const std::string& name) {
  std::filesystem::create_directories(ROVER_SCREENSHOT_DIR);
  const std::string path = std::string(ROVER_SCREENSHOT_DIR) + "/" + name;
  EXPECT_TRUE(widget.grab().save(QString::fromStdString(path))) << path;
  return path;
}

void Click(QWidget* widget, const QPointF& at) {
  QMouseEvent press(QEvent::MouseButtonPress, at, Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
  QMouseEvent release(QEvent::MouseButtonRelease, at, Qt::LeftButton, Qt::LeftButton, Qt::NoModifier);
  QApplication::sendEvent(widget, &press);
  QApplication::sendEvent(widget, &release);
}

// The thesis's roaming yard, with the ideal drive so the test's motions are exact.
proto::RoverConfig YardConfig() {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_sim()->set_world_file(std::string(ROVER_SOURCE_DIR) + "/deploy/worlds/roaming_yard.textproto");
  config.mutable_perception()->set_look_after_motion(true);
  return config;
}

TEST(GroundStationTest, ConnectsShowsTheRoverRunsCommandsAndReconnects) {
  auto server = std::make_unique<LoopbackServer>(YardConfig());
  const std::uint16_t port = server->port();
  MainWindow window("127.0.0.1", port);
  window.show();
  proto::TerrainMapData latest_map;
  QObject::connect(window.link(), &gui::LinkBridge::terrainMapReceived,
                   [&](const proto::TerrainMapData& m) { latest_map = m; });

  ASSERT_TRUE(ProcessUntil([&] { return window.connection_bar()->StateText() == "connected"; }, 10.0));
  ASSERT_TRUE(ProcessUntil([&] { return window.map_view()->track_length() > 0; }, 5.0));
  EXPECT_FALSE(window.stereo_view()->has_images());

  // A click on the map designates a goal at the clicked yard position.
  Click(window.map_view(), window.map_view()->ToWidget(4.0, 5.0));
  ASSERT_TRUE(window.map_view()->goal_m().has_value());
  EXPECT_NEAR(window.map_view()->goal_m()->x(), 4.0, 0.05);
  EXPECT_NEAR(window.map_view()->goal_m()->y(), 5.0, 0.05);
  EXPECT_NE(window.event_log()->TextAt(window.event_log()->count() - 1).indexOf("goal designated"), -1);

  // A routine requested from the panel runs to COMPLETED and the map follows the rover.
  proto::Command drive;
  drive.mutable_drive_forward()->set_distance_m(1.0);
  const quint32 sequence = window.routines()->Request(drive, "drive 1 m");
  ASSERT_NE(sequence, 0u);
  ASSERT_TRUE(ProcessUntil([&] { return window.routines()->StateOf(sequence) == "COMPLETED"; }, 10.0))
      << window.routines()->StateOf(sequence).toStdString();
  // Each motion ends with a look: the pair, its terrain map and the world map reach the views.
  ASSERT_TRUE(ProcessUntil([&] { return window.stereo_view()->has_images(); }, 10.0));
  ASSERT_TRUE(ProcessUntil([&] { return window.terrain_view()->world_points() > 0; }, 10.0));
  ASSERT_TRUE(ProcessUntil([&] { return window.sky_view()->has_image(); }, 10.0));
  // A click on a mapped pixel of the left image designates a sample there, and the arm's routine
  // buttons then work on it. (A pixel can fail the click's own left-right check: try a few.)
  ASSERT_TRUE(ProcessUntil([&] { return latest_map.pixels_uv_size() >= 2; }, 10.0)) << "no terrain map with points";
  ASSERT_EQ(latest_map.frame_id(), window.stereo_view()->frame_id());
  // Nearest points first (lowest in the image): the horizon's are beyond the triangulation's range.
  std::vector<int> order(latest_map.pixels_uv_size() / 2);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return latest_map.pixels_uv(2 * a + 1) > latest_map.pixels_uv(2 * b + 1); });
  for (std::size_t k = 0; k < std::min<std::size_t>(5, order.size()) && window.routines()->selected_sample() == 0; ++k) {
    const int i = order[k];
    const std::optional<QPointF> at =
        window.stereo_view()->LeftImageToLabel(latest_map.pixels_uv(2 * i), latest_map.pixels_uv(2 * i + 1));
    ASSERT_TRUE(at.has_value());
    const std::optional<QPointF> back = window.stereo_view()->LeftLabelToImage(*at);
    ASSERT_TRUE(back.has_value());
    EXPECT_NEAR(back->x(), latest_map.pixels_uv(2 * i), 1e-6);
    const int rows = window.routines()->row_count();
    Click(window.stereo_view()->left_label(), *at);
    ASSERT_EQ(window.routines()->row_count(), rows + 1) << "the click sent no designation";
    ProcessUntil([&] { return window.routines()->selected_sample() != 0; }, 10.0);
  }
  EXPECT_NE(window.routines()->selected_sample(), 0u) << "no click on the map's points designated a sample";

  // The arm's telemetry draws MicroArm-I on the rover: base, shoulder, elbow, wrist, tool.
  ASSERT_TRUE(ProcessUntil([&] { return window.terrain_view()->arm_links() >= 3; }, 5.0));
  Pump(0.5);
  const std::string main_shot = Screenshot(window, "ground_station.png");
  EXPECT_TRUE(std::filesystem::file_size(main_shot) > 10000u);

  // The 3D view renders (a uniform grab would mean an empty GL surface).
  auto* tabs = window.findChild<QTabWidget*>();
  ASSERT_NE(tabs, nullptr);
  tabs->setCurrentWidget(window.terrain_view());
  Pump(0.5);
  const QImage view = window.terrain_view()->grab().toImage();
  ASSERT_FALSE(view.isNull());
  const QRgb corner = view.pixel(2, 2), centre = view.pixel(view.width() / 2, view.height() / 2);
  EXPECT_NE(corner, centre) << "the 3D view looks empty";
  Screenshot(window, "ground_station_3d.png");
  tabs->setCurrentWidget(window.sky_view());
  Pump(0.3);
  Screenshot(window, "ground_station_sky.png");

  // The server goes away: the console says so, stays responsive, and reconnects by itself.
  server.reset();
  ASSERT_TRUE(ProcessUntil([&] { return window.connection_bar()->StateText() != "connected"; }, 5.0));
  QString error;
  EXPECT_EQ(window.link()->Send(drive, &error), 0u);
  Screenshot(window, "ground_station_link_down.png");
  server = std::make_unique<LoopbackServer>(YardConfig(), port);
  EXPECT_TRUE(ProcessUntil([&] { return window.connection_bar()->StateText() == "connected"; }, 10.0));
}

TEST(GroundStationTest, ReplayPlaysAnArchiveIntoTheViewsAndSeeksBack) {
  const std::string path = ::testing::TempDir() + "/ground_station_replay.rover-archive";
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
  {
    auto writer = ArchiveWriter::Open(path, DefaultArchiveOptions(), "test");
    ASSERT_TRUE(writer.ok()) << writer.status().message();
    for (int i = 0; i < 50; ++i) {
      proto::Envelope t = NewEnvelope();
      t.mutable_telemetry()->set_rover_time_s(i);
      t.mutable_telemetry()->mutable_estimate()->set_x_m(0.1 * i);
      (*writer)->Record(EnvelopeRecorder::Direction::kSent, 0, t);
      if (i == 10 || i == 40) {
        proto::Envelope e = NewEnvelope();
        e.mutable_event()->set_text("event at " + std::to_string(i));
        (*writer)->RecordDurable(EnvelopeRecorder::Direction::kSent, 0, e);
      }
    }
  }
  std::vector<std::int64_t> wall_us;
  auto recorded = gui::ReplayBar::Load(path, &wall_us);
  ASSERT_TRUE(recorded.ok()) << recorded.status().message();
  ASSERT_EQ(recorded->size(), 52u);
  MainWindow window("127.0.0.1", 1, nullptr, /*connect_now=*/false);
  double last_x = -1.0;
  int events = 0;
  QObject::connect(window.link(), &gui::LinkBridge::telemetryReceived, [&](const proto::Telemetry& t) { last_x = t.estimate().x_m(); });
  QObject::connect(window.link(), &gui::LinkBridge::eventReceived, [&](const proto::Event&) { ++events; });
  auto* bar = new gui::ReplayBar(std::move(recorded).value(), wall_us, window.link(), 1.0);
  window.AddTopBar(bar);
  window.show();
  bar->SeekTo(1e9);  // to the end
  EXPECT_EQ(bar->played(), 52u);
  EXPECT_DOUBLE_EQ(last_x, 4.9);
  EXPECT_EQ(events, 2);
  bar->SeekTo(0.0);  // back to the start: the views show the first telemetry again, events are not replayed
  EXPECT_LT(last_x, 4.9);
  EXPECT_LT(bar->played(), 52u);
  EXPECT_EQ(events, 2);
  bar->Play();  // at 1000x the rest plays within the bound
  bar->findChild<QDoubleSpinBox*>()->setValue(1000.0);
  EXPECT_TRUE(ProcessUntil([&] { return bar->played() == 52u; }, 10.0));
  EXPECT_DOUBLE_EQ(last_x, 4.9);
  Screenshot(window, "ground_station_replay.png");
}

}  // namespace
}  // namespace rover

int main(int argc, char** argv) {
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
