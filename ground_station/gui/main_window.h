#pragma once

#include <QMainWindow>
#include <QStringList>

#include "proto/navigation.pb.h"
#include "proto/telemetry.pb.h"

class QLabel;
class QTabWidget;

class QVBoxLayout;

namespace rover::gui {

class ConnectionBar;
class ErrorPlot;
class EventLog;
class ExecutivePanel;
class LinkBridge;
class MapView;
class MicroCameraView;
class NavPanel;
class RoutinesPanel;
class SampleBook;
class SamplesPanel;
class SkyView;
class StereoView;
class TerrainView;
class TrenchPanel;

// The operator's console, after the thesis's GUI (fig. 2.4): the map with the rover and goals,
// the stereo images, the 3D terrain, the routines with their progress, and the event log; with the
// state estimator's tracks on the map, its last registration under it and the position error
// against step in a tab beside it (figs. 4.9-4.12).
class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  // `connect_now` false: the console starts disconnected (a replay feeds it instead).
  MainWindow(const QString& host, quint16 port, QWidget* parent = nullptr, bool connect_now = true);
  // Puts a bar (the replay's timeline) above the views.
  void AddTopBar(QWidget* bar);

  LinkBridge* link() const { return link_; }
  ConnectionBar* connection_bar() const { return connection_bar_; }
  MapView* map_view() const { return map_view_; }
  StereoView* stereo_view() const { return stereo_view_; }
  SkyView* sky_view() const { return sky_view_; }
  TerrainView* terrain_view() const { return terrain_view_; }
  MicroCameraView* micro_camera_view() const { return micro_camera_view_; }
  RoutinesPanel* routines() const { return routines_; }
  EventLog* event_log() const { return event_log_; }
  ErrorPlot* error_plot() const { return error_plot_; }
  QLabel* registration_label() const { return registration_label_; }
  SampleBook* sample_book() const { return sample_book_; }
  SamplesPanel* samples_panel() const { return samples_panel_; }
  NavPanel* nav_panel() const { return nav_panel_; }
  ExecutivePanel* executive_panel() const { return executive_panel_; }
  TrenchPanel* trench_panel() const { return trench_panel_; }

  // Brings the view tab with this title to the front; false (and nothing changes) when there is
  // no such tab. `ViewTabTitles` lists them.
  bool ShowViewTab(const QString& title);
  QStringList ViewTabTitles() const;

 public slots:
  // Shows one telemetry message in the views (what the link's telemetry does).
  void ShowTelemetry(const rover::proto::Telemetry& telemetry);

 private:
  void ConnectSamples();
  void ConnectNavigation();
  void ConnectExecutive();

  LinkBridge* link_;
  ConnectionBar* connection_bar_;
  MapView* map_view_;
  StereoView* stereo_view_;
  SkyView* sky_view_;
  TerrainView* terrain_view_;
  MicroCameraView* micro_camera_view_;
  RoutinesPanel* routines_;
  EventLog* event_log_;
  ErrorPlot* error_plot_;
  QLabel* registration_label_;
  SampleBook* sample_book_;
  SamplesPanel* samples_panel_;
  NavPanel* nav_panel_;
  ExecutivePanel* executive_panel_;
  TrenchPanel* trench_panel_;
  proto::YardOutline yard_;
  QTabWidget* views_;
  QVBoxLayout* layout_;
};

}  // namespace rover::gui
