#pragma once

#include <optional>

#include <QImage>
#include <QWidget>

#include "common/geometry/pose2.h"
#include "proto/imagery.pb.h"

namespace rover::gui {

// The overhead sky camera's image of the yard (thesis 4.3), with the rover's estimated pose
// (blue) and the ground truth (white) drawn through the camera's yard<->pixel polynomials. A
// click designates a goal at the clicked yard position.
class SkyView : public QWidget {
  Q_OBJECT

 public:
  explicit SkyView(QWidget* parent = nullptr);
  void SetSky(const proto::SkyImage& sky);
  void SetPose(const Pose2& estimate, const std::optional<Pose2>& truth);
  bool has_image() const { return !image_.isNull(); }
  // Yard metres -> image pixel through the sky calibration; nullopt without one.
  std::optional<QPointF> ImageFromYard(double x_m, double y_m) const;
  std::optional<QPointF> YardFromImage(const QPointF& pixel) const;

 signals:
  void goalDesignated(double x_m, double y_m);

 protected:
  void paintEvent(QPaintEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;

 private:
  QRectF ImageRect() const;
  QImage image_;
  proto::SkyImage sky_;
  std::optional<Pose2> estimate_, truth_;
};

// Evaluates a third-degree polynomial in (a, b) with coefficients ordered 1, a, b, a2, ab, b2,
// a3, a2b, ab2, b3 (the SkyImage layout).
double EvaluateCubic(const google::protobuf::RepeatedField<double>& c, double a, double b);

}  // namespace rover::gui
