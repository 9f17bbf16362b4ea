#pragma once

#include <QMainWindow>

class QVBoxLayout;

namespace rover::gui {

class ConnectionBar;
class EventLog;
class LinkBridge;
class MapView;
class MicroCameraView;
class RoutinesPanel;
class SkyView;
class StereoView;
class TerrainView;

// The operator's console, after the thesis's GUI (fig. 2.4): the map with the rover and goals,
// the stereo images, the 3D terrain, the routines with their progress, and the event log.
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

 private:
  LinkBridge* link_;
  ConnectionBar* connection_bar_;
  MapView* map_view_;
  StereoView* stereo_view_;
  SkyView* sky_view_;
  TerrainView* terrain_view_;
  MicroCameraView* micro_camera_view_;
  RoutinesPanel* routines_;
  EventLog* event_log_;
  QVBoxLayout* layout_;
};

}  // namespace rover::gui
