#include "ground_station/gui/nav_panel.h"

#include <cmath>

#include <QCheckBox>
#include <QDoubleSpinBox>
#include <QGridLayout>
#include <QLabel>
#include <QPushButton>

#include "ground_station/gui/map_view.h"
#include "ground_station/gui/routines_panel.h"

namespace rover::gui {

NavPanel::NavPanel(MapView* map, RoutinesPanel* routines, QWidget* parent) : QWidget(parent), map_(map), routines_(routines) {
  auto* layout = new QGridLayout(this);
  layout->setContentsMargins(4, 2, 4, 2);
  goal_label_ = new QLabel("no goal: click the map");
  go_ = new QPushButton("Go");
  go_->setToolTip("drive to the goal with the potential-flow planner (goto)");
  go_->setEnabled(false);
  obstacle_mode_ = new QCheckBox("click adds an obstacle, radius");
  radius_m_ = new QDoubleSpinBox;
  radius_m_->setRange(0.05, 3.0);
  radius_m_->setSingleStep(0.05);
  radius_m_->setValue(0.25);
  radius_m_->setSuffix(" m");
  auto* clear = new QPushButton("Clear obstacles");
  clear->setToolTip("remove the operator's obstacles (the maps' stay)");
  status_ = new QLabel("navigation: idle");
  status_->setWordWrap(true);
  layout->addWidget(goal_label_, 0, 0, 1, 2);
  layout->addWidget(go_, 0, 2);
  layout->addWidget(obstacle_mode_, 1, 0);
  layout->addWidget(radius_m_, 1, 1);
  layout->addWidget(clear, 1, 2);
  layout->addWidget(status_, 2, 0, 1, 3);
  layout->setColumnStretch(0, 1);

  connect(go_, &QPushButton::clicked, this, [this] { Go(); });
  auto mode = [this] {
    map_->SetClickMode(obstacle_mode_->isChecked() ? MapView::ClickMode::kObstacle : MapView::ClickMode::kGoal, radius_m_->value());
  };
  connect(obstacle_mode_, &QCheckBox::toggled, this, mode);
  connect(radius_m_, qOverload<double>(&QDoubleSpinBox::valueChanged), this, mode);
  connect(map_, &MapView::goalDesignated, this, &NavPanel::SetGoal);
  connect(map_, &MapView::obstacleDesignated, this, [this](double x, double y, double r) {
    proto::Command c;
    proto::ObstacleAdd* add = c.mutable_obstacle()->mutable_add();
    add->set_x_m(x);
    add->set_y_m(y);
    add->set_radius_m(r);
    routines_->Request(c, QString("obstacle at (%1, %2) m, r %3 m").arg(x, 0, 'f', 2).arg(y, 0, 'f', 2).arg(r, 0, 'f', 2));
  });
  connect(clear, &QPushButton::clicked, this, [this] {
    proto::Command c;
    c.mutable_obstacle()->mutable_clear();
    routines_->Request(c, "clear obstacles");
  });
}

bool NavPanel::go_enabled() const { return go_->isEnabled(); }
QString NavPanel::status_text() const { return status_->text(); }

void NavPanel::SetGoal(double x_m, double y_m) {
  goal_m_ = QPointF(x_m, y_m);
  goal_label_->setText(QString("goal (%1, %2) m").arg(x_m, 0, 'f', 2).arg(y_m, 0, 'f', 2));
  go_->setEnabled(true);
}

quint32 NavPanel::Go() {
  if (!goal_m_) return 0;
  proto::Command c;
  c.mutable_goto_()->set_x_m(goal_m_->x());
  c.mutable_goto_()->set_y_m(goal_m_->y());
  last_goto_ = routines_->Request(c, QString("go to (%1, %2) m").arg(goal_m_->x(), 0, 'f', 2).arg(goal_m_->y(), 0, 'f', 2));
  return last_goto_;
}

void NavPanel::ShowStatus(const proto::NavigationStatus& s) {
  if (s.routine().empty()) {
    status_->setText(QString("navigation: idle, %1 obstacle(s)").arg(s.obstacles_size()));
    return;
  }
  QString text = QString("%1 (%2): step %3 of %4").arg(QString::fromStdString(s.routine())).arg(QString::fromStdString(s.planner())).arg(s.step()).arg(s.max_steps());
  if (s.has_goal() && std::isfinite(s.distance_to_goal_m())) text += QString(", %1 m to the goal").arg(s.distance_to_goal_m(), 0, 'f', 2);
  if (!s.last_decision().empty()) text += ": " + QString::fromStdString(s.last_decision());
  status_->setText(text);
}

}  // namespace rover::gui
