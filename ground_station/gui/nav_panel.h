#pragma once

#include <optional>

#include <QPointF>
#include <QWidget>

#include "proto/navigation.pb.h"

class QCheckBox;
class QDoubleSpinBox;
class QLabel;
class QPushButton;

namespace rover::gui {

class MapView;
class RoutinesPanel;

// Under the map: the designated goal with Go (sends goto), the obstacle tool (a click on the map
// adds an obstacle of the chosen radius; Clear removes the operator's), and what the navigator is
// doing (step, distance to the goal, its last decision) from the telemetry.
class NavPanel : public QWidget {
  Q_OBJECT

 public:
  NavPanel(MapView* map, RoutinesPanel* routines, QWidget* parent = nullptr);
  bool go_enabled() const;
  QString status_text() const;
  // Presses Go, as the operator would; the goto's sequence, 0 when none was sent.
  quint32 Go();
  quint32 last_goto() const { return last_goto_; }

 public slots:
  void SetGoal(double x_m, double y_m);
  void ShowStatus(const rover::proto::NavigationStatus& status);

 private:
  MapView* map_;
  RoutinesPanel* routines_;
  QLabel* goal_label_;
  QPushButton* go_;
  QCheckBox* obstacle_mode_;
  QDoubleSpinBox* radius_m_;
  QLabel* status_;
  std::optional<QPointF> goal_m_;
  quint32 last_goto_ = 0;
};

}  // namespace rover::gui
