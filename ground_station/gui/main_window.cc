#include "ground_station/gui/main_window.h"

#include <QLabel>
#include <QSplitter>
#include <QStatusBar>
#include <QTabWidget>
#include <QVBoxLayout>

#include "ground_station/gui/connection_bar.h"
#include "ground_station/gui/error_plot.h"
#include "ground_station/gui/estimation_readout.h"
#include "ground_station/gui/event_log.h"
#include "ground_station/gui/executive_panel.h"
#include "ground_station/gui/link_bridge.h"
#include "ground_station/gui/map_view.h"
#include "ground_station/gui/micro_camera_view.h"
#include "ground_station/gui/nav_field.h"
#include "ground_station/gui/nav_panel.h"
#include "ground_station/gui/routines_panel.h"
#include "ground_station/gui/sample_book.h"
#include "ground_station/gui/sample_list.h"
#include "ground_station/gui/samples_panel.h"
#include "ground_station/gui/sky_view.h"
#include "ground_station/gui/stereo_view.h"
#include "ground_station/gui/terrain_view.h"
#include "ground_station/gui/trench_panel.h"

namespace rover::gui {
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
  error_plot_ = new ErrorPlot;
  sample_book_ = new SampleBook(this);
  samples_panel_ = new SamplesPanel(sample_book_);
  // The executive's and the trench's commands go through the routines panel, so they get a row
  // with their life cycle there too.
  const CommandSender send = [this](const proto::Command& c, const QString& what) { return routines_->Request(c, what); };
  executive_panel_ = new ExecutivePanel(send);
  trench_panel_ = new TrenchPanel(send);
  registration_label_ = new QLabel("registration: no telemetry yet");
  registration_label_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  registration_label_->setWordWrap(true);
  registration_label_->setContentsMargins(6, 2, 6, 2);

  auto* views = views_ = new QTabWidget;
  views->addTab(stereo_view_, "Stereo images");
  views->addTab(terrain_view_, "3D terrain");
  views->addTab(sky_view_, "Sky camera");
  views->addTab(micro_camera_view_, "Micro-camera");
  views->addTab(error_plot_, "Position error");
  views->addTab(executive_panel_, "Executive");
  auto* map_column = new QWidget;
  auto* map_layout = new QVBoxLayout(map_column);
  map_layout->setContentsMargins(0, 0, 0, 0);
  map_layout->setSpacing(0);
  map_layout->addWidget(map_view_, 1);
  nav_panel_ = new NavPanel(map_view_, routines_);
  map_layout->addWidget(nav_panel_);
  map_layout->addWidget(registration_label_);
  auto* top = new QSplitter(Qt::Horizontal);
  top->addWidget(map_column);
  top->addWidget(views);
  top->setStretchFactor(0, 1);
  top->setStretchFactor(1, 1);
  auto* bottom = new QSplitter(Qt::Horizontal);
  auto* routines_column = new QSplitter(Qt::Vertical);
  routines_column->addWidget(routines_);
  routines_column->addWidget(trench_panel_);
  routines_column->setStretchFactor(0, 1);
  bottom->addWidget(routines_column);
  bottom->addWidget(samples_panel_);
  bottom->addWidget(event_log_);
  bottom->setSizes({470, 700, 260});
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

  connect(link_, &LinkBridge::telemetryReceived, this, &MainWindow::ShowTelemetry);
  connect(link_, &LinkBridge::eventReceived, event_log_, &EventLog::AddEvent);
  connect(link_, &LinkBridge::ackReceived, micro_camera_view_, &MicroCameraView::OnAck);
  connect(link_, &LinkBridge::stereoPairReceived, stereo_view_, &StereoView::SetPair);
  ConnectSamples();
  ConnectNavigation();
  ConnectExecutive();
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
  // Who the rover says this console is (its certificate), beside the status line.
  auto* identity = new QLabel("not connected");
  identity->setObjectName("identityLabel");
  statusBar()->addPermanentWidget(identity);
  connect(link_, &LinkBridge::linkStateChanged, identity, [this, identity](LinkState state, const QString&) {
    identity->setText(state == LinkState::kConnected ? QString::fromStdString(IdentityText(link_->welcome()))
                                                     : QString("not connected"));
  });
  if (connect_now) connection_bar_->ConnectNow();
}

void MainWindow::ConnectNavigation() {
  connect(link_, &LinkBridge::linkStateChanged, this, [this](LinkState state, const QString&) {
    if (state != LinkState::kConnected) return;
    yard_ = link_->welcome().yard();
    map_view_->SetYardOutline(yard_);
  });
  connect(link_, &LinkBridge::worldMapReceived, map_view_, &MapView::SetWorldMap);
  connect(link_, &LinkBridge::telemetryReceived, this, [this](const proto::Telemetry& t) {
    if (!t.has_navigation()) return;
    const Pose2 rover{t.estimate().x_m(), t.estimate().y_m(), t.estimate().yaw_rad()};
    map_view_->SetNavigation(t.navigation(), ComputeNavField(t.navigation(), yard_, rover));
    nav_panel_->ShowStatus(t.navigation());
  });
}

void MainWindow::ConnectExecutive() {
  connect(link_, &LinkBridge::telemetryReceived, executive_panel_, &ExecutivePanel::OnTelemetry);
  connect(link_, &LinkBridge::ackReceived, executive_panel_, &ExecutivePanel::OnAck);
  connect(link_, &LinkBridge::ackReceived, trench_panel_, &TrenchPanel::OnAck);
  connect(map_view_, &MapView::goalDesignated, executive_panel_, &ExecutivePanel::SetGoal);
  // An observer's certificate can never command: its Start, Stop and Dig are greyed, with why.
  connect(link_, &LinkBridge::linkStateChanged, this, [this](LinkState state, const QString&) {
    if (state != LinkState::kConnected) return;
    const bool can = link_->welcome().certificate_role() != proto::ROLE_OBSERVER;
    const QString why = "this console's certificate is an observer's: it may watch, not command";
    executive_panel_->SetCanCommand(can, why);
    trench_panel_->SetCanCommand(can, why);
  });
}

void MainWindow::ConnectSamples() {
  connect(link_, &LinkBridge::telemetryReceived, sample_book_, &SampleBook::OnTelemetry);
  connect(link_, &LinkBridge::ackReceived, sample_book_, &SampleBook::OnAck);
  connect(link_, &LinkBridge::ackReceived, this, [this](const proto::CommandAck& ack) {
    if (ack.state() == proto::ACK_COMPLETED && ack.has_segment_result()) stereo_view_->SetSegmentation(ack.segment_result());
  });
  connect(stereo_view_, &StereoView::segmentationProblem, this, [this](const QString& why) {
    event_log_->AddNote("segmentation overlay: " + why, proto::SEVERITY_WARNING_LO);
  });
  // A click (or a blob's centroid) designates through the routines panel; the book remembers
  // where, to mark the sample in that frame once the rover names it.
  connect(stereo_view_, &StereoView::leftImageClicked, this, [this](quint64 frame_id, double u, double v) {
    const quint32 sequence = routines_->DesignateAt(frame_id, u, v);
    sample_book_->NoteClick(link_->welcome().client_id(), sequence, frame_id, u, v);
  });
  auto redraw = [this] {
    std::vector<KnownSample> all = sample_book_->designated();
    for (const KnownSample& s : sample_book_->cached()) all.push_back(s);
    stereo_view_->SetSamples(all, routines_->selected_sample());
    map_view_->SetSamples(all, routines_->selected_sample());
  };
  connect(sample_book_, &SampleBook::changed, this, redraw);
  connect(routines_, &RoutinesPanel::sampleSelected, this, [this, redraw](quint32 id) {
    samples_panel_->list()->SetPicked(id);
    redraw();
  });
  connect(samples_panel_->list(), &SampleList::samplePicked, this, [this](quint32 id) {
    const std::optional<KnownSample> s = sample_book_->Find(id);
    if (!s) return;
    routines_->SelectSample(id, QString("at (%1, %2) m in the yard (picked from the list)")
                                    .arg(s->record.found_world_m().x(), 0, 'f', 2)
                                    .arg(s->record.found_world_m().y(), 0, 'f', 2));
  });
}

bool MainWindow::ShowViewTab(const QString& title) {
  for (int i = 0; i < views_->count(); ++i) {
    if (views_->tabText(i) == title) {
      views_->setCurrentIndex(i);
      return true;
    }
  }
  return false;
}

QStringList MainWindow::ViewTabTitles() const {
  QStringList titles;
  for (int i = 0; i < views_->count(); ++i) titles << views_->tabText(i);
  return titles;
}

void MainWindow::ShowTelemetry(const proto::Telemetry& t) {
  const EstimationReadout readout = ReadEstimation(t);
  if (readout.estimate) {
    map_view_->SetPose(*readout.estimate, readout.truth, readout.dead_reckoned, readout.covariance);
    sky_view_->SetPose(*readout.estimate, readout.truth);
    terrain_view_->SetRoverPose(*readout.estimate);
    error_plot_->AddPoses(*readout.estimate, readout.dead_reckoned, readout.truth);
  }
  if (t.has_arm()) terrain_view_->SetArm(t.arm());
  registration_label_->setText(QString::fromStdString(RegistrationLine(t)));
  // Fused green, refused amber, anything else (no map yet, no filter) plain.
  const bool refused = t.registration().registered() && !t.registration().fused();
  registration_label_->setStyleSheet(!t.registration().registered() ? QString()
                                     : refused                      ? QString("color: rgb(190, 110, 0);")
                                                                    : QString("color: rgb(20, 130, 40);"));
  statusBar()->showMessage(QString("rover time %1 s   odometer %2 m   %3 client(s)   %4")
                               .arg(t.rover_time_s(), 0, 'f', 1)
                               .arg(t.odometer_m(), 0, 'f', 2)
                               .arg(t.connected_clients())
                               .arg(t.active_command().empty()
                                        ? QString("idle")
                                        : QString("%1 %2%").arg(QString::fromStdString(t.active_command())).arg(t.active_progress_pct())));
}

void MainWindow::AddTopBar(QWidget* bar) { layout_->insertWidget(0, bar); }

}  // namespace rover::gui
