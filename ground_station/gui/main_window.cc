#include "ground_station/gui/main_window.h"

#include <QLabel>
#include <QSplitter>
#include <QStatusBar>
#include <QTabWidget>
#include <QVBoxLayout>

#include "ground_station/gui/connection_bar.h"
#include "ground_station/gui/event_log.h"
#include "ground_station/gui/link_bridge.h"
#include "ground_station/gui/map_view.h"
#include "ground_station/gui/micro_camera_view.h"
#include "ground_station/gui/routines_panel.h"
#include "ground_station/gui/sky_view.h"
#include "ground_station/gui/stereo_view.h"
#include "ground_station/gui/terrain_view.h"

namespace rover::gui {
namespace {
Pose2 FromProto(const proto::Pose2D& p) { return {p.x_m(), p.y_m(), p.yaw_rad()}; }
}  // namespace

MainWindow::MainWindow(const QString& host, quint16 port, QWidget* parent, bool connect_now) : QMainWindow(parent) {
  setWindowTitle("LSR ground station");
  link_ = new LinkBridge(this);
  connection_bar_ = new ConnectionBar(link_, host, port);
  map_view_ = new MapView;
  stereo_view_ = new StereoView;
  sky_view_ = new SkyView;
  terrain_view_ = new TerrainView;
  micro_camera_view_ = new MicroCameraView;
  routines_ = new RoutinesPanel(link_);
  event_log_ = new EventLog;

  auto* views = new QTabWidget;
  views->addTab(stereo_view_, "Stereo images");
  views->addTab(terrain_view_, "3D terrain");
  views->addTab(sky_view_, "Sky camera");
  views->addTab(micro_camera_view_, "Micro-camera");
  auto* top = new QSplitter(Qt::Horizontal);
  top->addWidget(map_view_);
  top->addWidget(views);
  top->setStretchFactor(0, 1);
  top->setStretchFactor(1, 1);
  auto* bottom = new QSplitter(Qt::Horizontal);
  bottom->addWidget(routines_);
  bottom->addWidget(event_log_);
  bottom->setSizes({700, 580});
  auto* vertical = new QSplitter(Qt::Vertical);
  vertical->addWidget(top);
  vertical->addWidget(bottom);
  vertical->setStretchFactor(0, 3);
  vertical->setStretchFactor(1, 2);

  auto* central = new QWidget;
  layout_ = new QVBoxLayout(central);
  layout_->setContentsMargins(0, 0, 0, 0);
  layout_->addWidget(connection_bar_);
  layout_->addWidget(vertical, 1);
  setCentralWidget(central);
  resize(1280, 860);

  connect(link_, &LinkBridge::telemetryReceived, this, [this](const proto::Telemetry& t) {
    const Pose2 estimate = FromProto(t.estimate());
    const std::optional<Pose2> truth =
        t.has_ground_truth() ? std::optional<Pose2>(FromProto(t.ground_truth())) : std::nullopt;
    map_view_->SetPose(estimate, truth);
    sky_view_->SetPose(estimate, truth);
    terrain_view_->SetRoverPose(estimate);
    if (t.has_arm()) terrain_view_->SetArm(t.arm());
    statusBar()->showMessage(QString("rover time %1 s   odometer %2 m   %3 client(s)   %4")
                                 .arg(t.rover_time_s(), 0, 'f', 1)
                                 .arg(t.odometer_m(), 0, 'f', 2)
                                 .arg(t.connected_clients())
                                 .arg(t.active_command().empty()
                                          ? QString("idle")
                                          : QString("%1 %2%").arg(QString::fromStdString(t.active_command())).arg(t.active_progress_pct())));
  });
  connect(link_, &LinkBridge::eventReceived, event_log_, &EventLog::AddEvent);
  connect(link_, &LinkBridge::ackReceived, micro_camera_view_, &MicroCameraView::OnAck);
  connect(link_, &LinkBridge::stereoPairReceived, stereo_view_, &StereoView::SetPair);
  connect(stereo_view_, &StereoView::leftImageClicked, routines_, &RoutinesPanel::DesignateAt);
  connect(link_, &LinkBridge::terrainMapReceived, stereo_view_, &StereoView::SetTerrainMap);
  connect(link_, &LinkBridge::terrainMapReceived, terrain_view_, &TerrainView::SetTerrainMap);
  connect(link_, &LinkBridge::worldMapReceived, terrain_view_, &TerrainView::SetWorldMap);
  connect(link_, &LinkBridge::skyImageReceived, sky_view_, &SkyView::SetSky);
  connect(link_, &LinkBridge::linkStateChanged, this, [this](LinkState state, const QString& detail) {
    event_log_->AddNote(QString("link %1: %2").arg(LinkStateName(state)).arg(detail),
                        state == LinkState::kDisconnected ? proto::SEVERITY_WARNING_LO : proto::SEVERITY_ACTIVITY_LO);
  });
  connect(routines_, &RoutinesPanel::requestFailed, this, [this](const QString& why) {
    event_log_->AddNote("not sent: " + why, proto::SEVERITY_WARNING_LO);
  });
  connect(sky_view_, &SkyView::goalDesignated, map_view_, &MapView::SetGoal);
  connect(map_view_, &MapView::goalDesignated, this, [this](double x, double y) {
    event_log_->AddNote(QString("goal designated at (%1, %2) m").arg(x, 0, 'f', 2).arg(y, 0, 'f', 2),
                        proto::SEVERITY_COMMAND);
  });
  if (connect_now) connection_bar_->ConnectNow();
}

void MainWindow::AddTopBar(QWidget* bar) { layout_->insertWidget(0, bar); }

}  // namespace rover::gui
