#pragma once

#include <optional>
#include <vector>

#include <QColor>
#include <QPointF>
#include <QWidget>

#include "common/geometry/pose2.h"
#include "ground_station/gui/estimation_readout.h"
#include "ground_station/gui/nav_field.h"
#include "proto/imagery.pb.h"
#include "proto/navigation.pb.h"
#include "ground_station/gui/sample_book.h"

namespace rover::gui {

// The operator's map: the yard seen from above, the rover's estimated (EKF) pose and track with the
// filter's 2-sigma position ellipse, the dead-reckoned track beside it, the ground truth when the
// rover reports one, and designated goals. A left click designates a goal.
class MapView : public QWidget {
  Q_OBJECT

 public:
  explicit MapView(QWidget* parent = nullptr);

  void SetYardSize(double size_x_m, double size_y_m);
  // The yard as the Welcome tells it: its size and its boundary polygon (drawn; the size alone
  // draws a rectangle).
  void SetYardOutline(const proto::YardOutline& yard);
  double yard_size_x_m() const { return size_x_m_; }
  double yard_size_y_m() const { return size_y_m_; }
  // The navigator's state from the telemetry (goal, obstacles, planned heading) and the field
  // the console computed from it (streamlines, the flow's grown bodies).
  void SetNavigation(const proto::NavigationStatus& status, const NavField& field);
  std::size_t streamline_count() const { return field_.streamlines.size(); }
  const std::vector<std::vector<QPointF>>& streamlines() const { return field_.streamlines; }
  int obstacle_count() const { return navigation_.obstacles_size(); }
  // The rocks the world map has found: its points binned on a 5 cm grid, a cell a rock where the
  // highest point stands more than half a wheel (3.25 cm) above the lowest of the cells round it.
  void SetWorldMap(const proto::WorldMapData& map);
  std::size_t rock_cells() const { return rocks_.size(); }
  static constexpr double kRockCellM = 0.05;
  // What a left click does: designate the goal (default) or an obstacle of `obstacle_radius_m`.
  enum class ClickMode { kGoal, kObstacle };
  void SetClickMode(ClickMode mode, double obstacle_radius_m = 0.2);
  ClickMode click_mode() const { return click_mode_; }
  static QColor StreamlineColor();
  static QColor ObstacleColor();
  static QColor RockColor();
  void SetPose(const Pose2& estimate, const std::optional<Pose2>& truth);
  // As above, with the dead-reckoned pose and the estimate's position covariance when the
  // telemetry has them (the ellipse follows the latest covariance; none drawn without one).
  void SetPose(const Pose2& estimate, const std::optional<Pose2>& truth, const std::optional<Pose2>& dead_reckoned,
               const std::optional<PositionCovariance>& covariance);
  // The samples the rover knows (designated: filled, cached: where they were found, hollow), the
  // one the routines work on ringed.
  void SetSamples(const std::vector<KnownSample>& samples, quint32 picked);
  std::size_t sample_count() const { return samples_.size(); }
  static QColor SampleColor();
  std::optional<QPointF> goal_m() const { return goal_m_; }
  std::size_t track_length() const { return track_.size(); }
  std::size_t dead_reckoned_track_length() const { return dead_reckoned_track_.size(); }
  // The ellipse drawn at the estimate (2 sigma), when there is one.
  std::optional<CovarianceEllipse> ellipse() const;

  // The colours the map draws with, for the legend, the error plot and tests.
  static QColor EstimateColor();
  static QColor DeadReckonedColor();
  static QColor TruthColor();
  static QColor EllipseColor();

  // Widget pixel <-> yard metres, for tests and clicks.
  QPointF ToWidget(double x_m, double y_m) const;
  QPointF ToYard(const QPointF& widget_px) const;

  QSize sizeHint() const override { return {420, 420}; }

 public slots:
  // Designates a goal as a click would (from the sky view, a script...).
  void SetGoal(double x_m, double y_m);

 signals:
  void goalDesignated(double x_m, double y_m);
  void obstacleDesignated(double x_m, double y_m, double radius_m);

 protected:
  void paintEvent(QPaintEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;

 private:
  double Scale() const;
  void DrawRover(class QPainter& painter, const Pose2& pose, const QColor& color, bool filled) const;
  void DrawEllipse(QPainter& painter) const;
  void DrawHeader(QPainter& painter) const;
  void DrawSamples(QPainter& painter) const;
  void DrawNavigation(QPainter& painter) const;

  double size_x_m_ = 6.0;
  double size_y_m_ = 6.0;
  std::optional<Pose2> estimate_;
  std::optional<Pose2> truth_;
  std::optional<Pose2> dead_reckoned_;
  std::optional<PositionCovariance> covariance_;
  std::vector<QPointF> track_;
  std::vector<QPointF> truth_track_;
  std::vector<QPointF> dead_reckoned_track_;
  std::optional<QPointF> goal_m_;
  std::vector<QPointF> outline_;
  proto::NavigationStatus navigation_;
  NavField field_;
  std::vector<QPointF> rocks_;  // cell centres
  ClickMode click_mode_ = ClickMode::kGoal;
  double obstacle_radius_m_ = 0.2;
  std::vector<KnownSample> samples_;
  quint32 picked_sample_ = 0;
};

}  // namespace rover::gui
