// The console against a loopback server under Xvfb: it connects, draws the rover on the map where
// telemetry puts it, takes a goal click, runs a command to completion, colours the terrain mesh by
// height in the 3D view, turns a click on the left image into the designation of the point under
// it, survives the server going away and reconnects by itself. Every wait is on a condition,
// bounded. Saves screenshots for people to look at.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <optional>
#include <utility>
#include <vector>
#include <thread>

#include <Eigen/Core>
#include <QApplication>
#include <QLabel>
#include <QMouseEvent>
#include <QSurfaceFormat>
#include <QDoubleSpinBox>
#include <QTabWidget>
#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>
#include <vtkRenderer.h>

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
#include "tests/support/test_pki.h"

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

// What the map shows at a yard position: the rover's fill is blue, the yard's soil brown.
bool IsRoverBlue(QRgb c) { return qBlue(c) > qRed(c) + 60; }
bool IsSoil(QRgb c) { return qRed(c) > qBlue(c) + 30; }

QRgb MapPixelAt(const gui::MapView& map, const QImage& image, double x_m, double y_m) {
  const QPointF at = map.ToWidget(x_m, y_m);
  return image.pixel(static_cast<int>(std::lround(at.x())), static_cast<int>(std::lround(at.y())));
}

// A yard point in the rover's body frame (forward, left) at `pose`.
QPointF BodyPoint(const proto::Pose2D& pose, double forward_m, double left_m) {
  const double c = std::cos(pose.yaw_rad()), s = std::sin(pose.yaw_rad());
  return {pose.x_m() + c * forward_m - s * left_m, pose.y_m() + s * forward_m + c * left_m};
}

// The 3D view against the terrain map it was given: of the mesh's flat triangles in view, how many
// show at their centre pixel the height colour of the default lookup table (hue 0 at the map's
// lowest point to 240 degrees at its highest, as TerrainView colours it), and the spread of the
// heights among those that do (a mesh of one colour matches a narrow band of heights only).
struct MeshColours {
  int sampled = 0;
  int matching = 0;
  double matched_span_deg = 0.0;  // highest minus lowest expected hue among the matches
  double share() const { return sampled ? static_cast<double>(matching) / sampled : 0.0; }
};

MeshColours MeshPixelsColouredByHeight(gui::TerrainView& view, const proto::TerrainMapData& map) {
  MeshColours out;
  const QImage image = view.grab().toImage();
  if (image.isNull() || map.points_xyz_m_size() < 9) return out;
  const auto& xyz = map.points_xyz_m();
  float lo = xyz[2], hi = xyz[2];
  for (int i = 2; i < xyz.size(); i += 3) lo = std::min(lo, xyz[i]), hi = std::max(hi, xyz[i]);
  const double range = std::max<double>(hi - lo, 0.05);
  const double c = std::cos(map.estimate().yaw_rad()), s = std::sin(map.estimate().yaw_rad());
  vtkRenderer* renderer = view.renderer();
  const double ratio = image.devicePixelRatio();
  double matched_lo = 1e9, matched_hi = -1e9;
  for (int t = 0; t + 2 < map.triangles_size(); t += 3) {
    double x = 0, y = 0, z = 0, zmin = 1e9, zmax = -1e9;
    for (int k = 0; k < 3; ++k) {
      const int i = static_cast<int>(map.triangles(t + k));
      x += xyz[3 * i] / 3.0, y += xyz[3 * i + 1] / 3.0, z += xyz[3 * i + 2] / 3.0;
      zmin = std::min<double>(zmin, xyz[3 * i + 2]), zmax = std::max<double>(zmax, xyz[3 * i + 2]);
    }
    if (zmax - zmin > 0.1 * range) continue;  // its corners' colours blend: not one height's
    renderer->SetWorldPoint(map.estimate().x_m() + c * x - s * y, map.estimate().y_m() + s * x + c * y, z, 1.0);
    renderer->WorldToDisplay();
    const double* d = renderer->GetDisplayPoint();
    const int px = static_cast<int>(std::lround(d[0] / ratio));
    const int py = static_cast<int>(std::lround(image.height() / ratio - 1 - d[1] / ratio));
    if (px < 0 || py < 0 || px >= image.width() || py >= image.height()) continue;
    ++out.sampled;
    const QColor seen = QColor(image.pixel(px, py)).toHsv();
    const double expected_deg = 240.0 * std::clamp((z - lo) / range, 0.0, 1.0);
    const double hue_deg = seen.hsvHueF() * 360.0;  // negative when grey
    if (seen.hsvSaturationF() > 0.5 && hue_deg >= 0 && std::abs(hue_deg - expected_deg) < 30.0) {
      ++out.matching;
      matched_lo = std::min(matched_lo, expected_deg), matched_hi = std::max(matched_hi, expected_deg);
    }
  }
  out.matched_span_deg = out.matching ? matched_hi - matched_lo : 0.0;
  return out;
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
  // One look at the end of each motion, as the views below expect (the safety monitor's look after
  // every increment would fuse registrations into the ideal drive's exact estimate).
  config.mutable_safety()->set_look_every_increment(false);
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
  std::optional<proto::Pose2D> estimate;
  QObject::connect(window.link(), &gui::LinkBridge::telemetryReceived,
                   [&](const proto::Telemetry& t) { estimate = t.estimate(); });
  struct LeftClick {
    quint64 frame_id;
    double u_px, v_px;
  };
  std::optional<LeftClick> sent_click;  // what the stereo view hands the routines panel to send
  QObject::connect(window.stereo_view(), &gui::StereoView::leftImageClicked,
                   [&](quint64 frame, double u, double v) { sent_click = LeftClick{frame, u, v}; });
  std::optional<proto::Point3> designated_at;
  QObject::connect(window.link(), &gui::LinkBridge::ackReceived, [&](const proto::CommandAck& a) {
    if (a.state() == proto::ACK_COMPLETED && a.has_arm_result() && a.arm_result().routine() == "designate_sample") {
      designated_at = a.arm_result().target_rover_m();
    }
  });

  ASSERT_TRUE(ProcessUntil([&] { return window.connection_bar()->StateText() == "connected"; }, 10.0));
  // The status bar says who the rover takes this console for: the certificate's identity.
  auto* identity = window.findChild<QLabel*>("identityLabel");
  ASSERT_NE(identity, nullptr);
  EXPECT_TRUE(ProcessUntil([&] { return identity->text() == "connected as commander (TLS, CN=commander)"; }, 5.0))
      << identity->text().toStdString();
  ASSERT_TRUE(ProcessUntil([&] { return window.map_view()->track_length() > 0 && estimate.has_value(); }, 5.0));
  EXPECT_FALSE(window.stereo_view()->has_images());
  const proto::Pose2D start = *estimate;

  // A click on the map designates a goal at the clicked yard position, marked where it was
  // clicked (the cross's centre is red).
  const QPointF goal_px = window.map_view()->ToWidget(4.0, 5.0);
  Click(window.map_view(), goal_px);
  ASSERT_TRUE(window.map_view()->goal_m().has_value());
  EXPECT_NEAR(window.map_view()->goal_m()->x(), 4.0, 0.05);
  EXPECT_NEAR(window.map_view()->goal_m()->y(), 5.0, 0.05);
  EXPECT_NE(window.event_log()->TextAt(window.event_log()->count() - 1).indexOf("goal designated"), -1);
  {
    const QImage map = window.map_view()->grab().toImage();
    const QRgb cross = map.pixel(static_cast<int>(std::lround(goal_px.x())), static_cast<int>(std::lround(goal_px.y())));
    EXPECT_TRUE(qRed(cross) > 180 && qGreen(cross) < 90) << "no goal marker at the click: " << std::hex << cross;
  }

  // A routine requested from the panel runs to COMPLETED and the map follows the rover.
  proto::Command drive;
  drive.mutable_drive_forward()->set_distance_m(1.0);
  const quint32 sequence = window.routines()->Request(drive, "drive 1 m");
  ASSERT_NE(sequence, 0u);
  ASSERT_TRUE(ProcessUntil([&] { return window.routines()->StateOf(sequence) == "COMPLETED"; }, 10.0))
      << window.routines()->StateOf(sequence).toStdString();
  // The map draws the rover where the telemetry puts it after the drive, and no longer where it
  // started: a point 15 cm to the rover's left is inside its body now and bare yard at the start.
  ASSERT_TRUE(ProcessUntil([&] { return std::hypot(estimate->x_m() - start.x_m(), estimate->y_m() - start.y_m()) > 0.99; }, 10.0));
  {
    const QImage map = window.map_view()->grab().toImage();
    const QPointF now = BodyPoint(*estimate, 0.0, 0.15), before = BodyPoint(start, 0.0, 0.15);
    const QRgb at_rover = MapPixelAt(*window.map_view(), map, now.x(), now.y());
    const QRgb at_start = MapPixelAt(*window.map_view(), map, before.x(), before.y());
    EXPECT_TRUE(IsRoverBlue(at_rover)) << "no rover at the telemetry's pose: " << std::hex << at_rover;
    EXPECT_TRUE(IsSoil(at_start)) << "the rover is still drawn where it started: " << std::hex << at_start;
  }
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
  int clicked = -1;
  for (std::size_t k = 0; k < std::min<std::size_t>(5, order.size()) && window.routines()->selected_sample() == 0; ++k) {
    const int i = order[k];
    clicked = i;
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
  ASSERT_NE(window.routines()->selected_sample(), 0u) << "no click on the map's points designated a sample";
  // The click asked for the clicked pixel of the shown frame...
  ASSERT_TRUE(sent_click.has_value());
  EXPECT_EQ(sent_click->frame_id, latest_map.frame_id());
  EXPECT_NEAR(sent_click->u_px, latest_map.pixels_uv(2 * clicked), 0.5);
  EXPECT_NEAR(sent_click->v_px, latest_map.pixels_uv(2 * clicked + 1), 0.5);
  // ... and the designation is the point under it: the rover matches the clicked pixel on its own,
  // a centimetre or so from the map's own match (measured 11 mm), where a click a few pixels off
  // lands several centimetres away at this range.
  ASSERT_TRUE(designated_at.has_value());
  const Eigen::Vector3d designated(designated_at->x_m(), designated_at->y_m(), designated_at->z_m());
  const Eigen::Vector3d mapped(latest_map.points_xyz_m(3 * clicked), latest_map.points_xyz_m(3 * clicked + 1),
                               latest_map.points_xyz_m(3 * clicked + 2));
  EXPECT_LT((designated - mapped).norm(), 0.02) << "designated " << designated.transpose() << ", clicked " << mapped.transpose();

  // The arm's telemetry draws MicroArm-I on the rover: base, shoulder, elbow, wrist, tool.
  ASSERT_TRUE(ProcessUntil([&] { return window.terrain_view()->arm_links() >= 3; }, 5.0));
  Screenshot(window, "ground_station.png");

  // The 3D view shows the terrain map's mesh where the map lies in the yard, coloured by height.
  auto* tabs = window.findChild<QTabWidget*>();
  ASSERT_NE(tabs, nullptr);
  tabs->setCurrentWidget(window.terrain_view());
  ASSERT_GT(window.terrain_view()->mesh_triangles(), 0u);
  // From the default viewpoint the rover's body and arm stand in front of about a third of the
  // mesh (they show their own grey and yellow there), so half of the triangles in view must show
  // their height's colour, over a spread of heights.
  MeshColours coloured;
  ProcessUntil([&] {
    coloured = MeshPixelsColouredByHeight(*window.terrain_view(), latest_map);
    return coloured.sampled >= 20 && coloured.share() >= 0.5 && coloured.matched_span_deg >= 60.0;
  }, 10.0);
  std::printf("3D view: %d of %d flat mesh triangles show their height's colour, over %.0f degrees of hue\n",
              coloured.matching, coloured.sampled, coloured.matched_span_deg);
  EXPECT_GE(coloured.sampled, 20) << "too few of the mesh's triangles in view";
  EXPECT_GE(coloured.share(), 0.5) << "too few of the mesh's triangles show their height's colour";
  EXPECT_GE(coloured.matched_span_deg, 60.0) << "the mesh's colour does not follow its height";
  Screenshot(window, "ground_station_3d.png");
  tabs->setCurrentWidget(window.sky_view());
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
