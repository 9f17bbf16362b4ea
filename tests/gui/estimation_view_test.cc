// The console's view of the state estimator: the dead-reckoned track and the EKF's 2-sigma ellipse
// on the map, checked pixel by pixel; the position-error plot, one point per new pose; the
// registration line; and the same against a loopback server that drives and looks.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <thread>
#include <vector>

#include <QApplication>
#include <QImage>
#include <QLabel>
#include <QSurfaceFormat>
#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>

#include "ground_station/gui/error_plot.h"
#include "ground_station/gui/estimation_readout.h"
#include "ground_station/gui/link_bridge.h"
#include "ground_station/gui/main_window.h"
#include "ground_station/gui/map_view.h"
#include "ground_station/gui/routines_panel.h"
#include "tests/support/loopback_server.h"
#include "tests/support/test_pki.h"

namespace rover {
namespace {

using gui::MapView;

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

double ColorDistance(QRgb a, const QColor& b) {
  return std::sqrt(std::pow(qRed(a) - b.red(), 2) + std::pow(qGreen(a) - b.green(), 2) + std::pow(qBlue(a) - b.blue(), 2));
}

// True when some pixel within `radius_px` of `at` is within `tolerance` of `color` (antialiased
// 2 px lines land on no exact pixel).
bool ColorNear(const QImage& image, const QPointF& at, const QColor& color, int radius_px = 2, double tolerance = 40.0) {
  const int cx = static_cast<int>(std::lround(at.x())), cy = static_cast<int>(std::lround(at.y()));
  for (int y = cy - radius_px; y <= cy + radius_px; ++y) {
    for (int x = cx - radius_px; x <= cx + radius_px; ++x) {
      if (x < 0 || y < 0 || x >= image.width() || y >= image.height()) continue;
      if (ColorDistance(image.pixel(x, y), color) < tolerance) return true;
    }
  }
  return false;
}

QImage Render(MapView& view) {
  // The grab's pixels are widget pixels (device pixel ratio 1 under Xvfb).
  QImage image = view.grab().toImage();
  EXPECT_EQ(image.size(), view.size());
  return image;
}

proto::Pose2D ToProto(const Pose2& p) {
  proto::Pose2D out;
  out.set_x_m(p.x_m);
  out.set_y_m(p.y_m);
  out.set_yaw_rad(p.yaw_rad);
  return out;
}

// A covariance with standard deviations sigma_major_m along angle_rad and sigma_minor_m across.
gui::PositionCovariance Rotated(double sigma_major_m, double sigma_minor_m, double angle_rad) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  const double a = sigma_major_m * sigma_major_m, b = sigma_minor_m * sigma_minor_m;
  return {a * c * c + b * s * s, (a - b) * c * s, a * s * s + b * c * c};
}

TEST(EstimationViewTest, DeadReckonedTrackIsDrawnInItsColourWhereItsPosesMap) {
  // The EKF holds y = 4 m; dead reckoning drifts south-east away from it.
  const std::vector<Pose2> ekf = {{1, 4, 0}, {2, 4, 0}, {3, 4, 0}, {4, 4, 0}};
  const std::vector<Pose2> dead_reckoned = {{1, 4, 0}, {2, 3.6, -0.38}, {3, 3.2, -0.38}, {4, 2.8, -0.38}};
  MapView with_dr, without_dr;
  for (MapView* view : {&with_dr, &without_dr}) {
    view->resize(600, 600);
    view->SetYardSize(6.0, 6.0);
  }
  for (std::size_t i = 0; i < ekf.size(); ++i) {
    with_dr.SetPose(ekf[i], std::nullopt, dead_reckoned[i], std::nullopt);
    without_dr.SetPose(ekf[i], std::nullopt);
  }
  EXPECT_EQ(with_dr.dead_reckoned_track_length(), dead_reckoned.size());
  EXPECT_EQ(without_dr.dead_reckoned_track_length(), 0u);
  const QImage image = Render(with_dr), plain = Render(without_dr);
  // Midway between successive dead-reckoned poses (clear of the rover's footprint at the last).
  for (std::size_t i = 0; i + 1 < dead_reckoned.size(); ++i) {
    const double x = 0.5 * (dead_reckoned[i].x_m + dead_reckoned[i + 1].x_m);
    const double y = 0.5 * (dead_reckoned[i].y_m + dead_reckoned[i + 1].y_m);
    const QPointF at = with_dr.ToWidget(x, y);
    EXPECT_TRUE(ColorNear(image, at, MapView::DeadReckonedColor())) << "no dead-reckoning colour at (" << x << ", " << y << ")";
    EXPECT_FALSE(ColorNear(plain, at, MapView::DeadReckonedColor())) << "dead-reckoning colour without dead reckoning";
    // Where the track is, not a smear: 12 px north of it the yard shows.
    EXPECT_FALSE(ColorNear(image, at + QPointF(0, -12), MapView::DeadReckonedColor())) << "at (" << x << ", " << y << ") + 12 px";
    // The EKF's own track keeps its colour.
    const QPointF on_ekf = with_dr.ToWidget(0.5 * (ekf[i].x_m + ekf[i + 1].x_m), 4.0);
    EXPECT_TRUE(ColorNear(image, on_ekf, MapView::EstimateColor()));
    EXPECT_FALSE(ColorNear(image, on_ekf, MapView::DeadReckonedColor())) << "segment " << i;
  }
}

TEST(EstimationViewTest, CovarianceEllipseLiesAtTwoSigmaAlongItsPrincipalAxes) {
  const double sigma_major_m = 0.4, sigma_minor_m = 0.2, angle_rad = DegToRad(30.0);
  const Pose2 pose{3.0, 3.0, 0.0};
  MapView view;
  view.resize(600, 600);
  view.SetYardSize(6.0, 6.0);
  view.SetPose(pose, std::nullopt, std::nullopt, Rotated(sigma_major_m, sigma_minor_m, angle_rad));
  ASSERT_TRUE(view.ellipse().has_value());
  EXPECT_NEAR(view.ellipse()->major_m, 2 * sigma_major_m, 1e-9);
  EXPECT_NEAR(view.ellipse()->minor_m, 2 * sigma_minor_m, 1e-9);
  EXPECT_NEAR(view.ellipse()->major_axis_rad, angle_rad, 1e-9);
  const QImage image = Render(view);
  std::filesystem::create_directories(ROVER_SCREENSHOT_DIR);
  image.save(QString(ROVER_SCREENSHOT_DIR) + "/map_view_ellipse.png");

  struct Axis {
    double angle_rad, sigma_m;
  };
  for (const Axis& axis : {Axis{angle_rad, sigma_major_m}, Axis{angle_rad + kPi / 2, sigma_minor_m},
                           Axis{angle_rad + kPi, sigma_major_m}, Axis{angle_rad - kPi / 2, sigma_minor_m}}) {
    auto at = [&](double sigmas) {
      return view.ToWidget(pose.x_m + sigmas * axis.sigma_m * std::cos(axis.angle_rad),
                           pose.y_m + sigmas * axis.sigma_m * std::sin(axis.angle_rad));
    };
    const double deg = RadToDeg(axis.angle_rad);
    EXPECT_TRUE(ColorNear(image, at(2.0), MapView::EllipseColor())) << "no ellipse at 2 sigma along " << deg << " deg";
    EXPECT_FALSE(ColorNear(image, at(1.5), MapView::EllipseColor())) << "ellipse at 1.5 sigma along " << deg << " deg";
    EXPECT_FALSE(ColorNear(image, at(2.5), MapView::EllipseColor())) << "ellipse at 2.5 sigma along " << deg << " deg";
  }
}

TEST(EstimationViewTest, WireCovarianceThatIsNotAPositionCovarianceIsNotDrawn) {
  proto::Telemetry t;
  *t.mutable_estimate() = ToProto({1, 2, 0});
  const gui::PositionCovariance good = Rotated(0.3, 0.1, 0.5);
  const double matrix[9] = {good.xx_m2, good.xy_m2, 0, good.xy_m2, good.yy_m2, 0, 0, 0, 0.01};
  for (double v : matrix) t.add_estimate_covariance(v);
  ASSERT_TRUE(gui::ReadEstimation(t).covariance.has_value());
  EXPECT_NEAR(gui::ReadEstimation(t).covariance->xy_m2, good.xy_m2, 1e-12);

  auto with = [&](int index, double value) {
    proto::Telemetry bad = t;
    bad.set_estimate_covariance(index, value);
    return gui::ReadEstimation(bad).covariance.has_value();
  };
  EXPECT_FALSE(with(0, std::nan("")));
  EXPECT_FALSE(with(4, std::numeric_limits<double>::infinity()));
  EXPECT_FALSE(with(0, -0.01));                   // a negative variance
  EXPECT_FALSE(with(1, good.xy_m2 + 1e-3));       // not symmetric, though positive definite
  proto::Telemetry not_psd = t;
  not_psd.set_estimate_covariance(1, 1.0);
  not_psd.set_estimate_covariance(3, 1.0);        // |xy| > sqrt(xx yy)
  EXPECT_FALSE(gui::ReadEstimation(not_psd).covariance.has_value());
  proto::Telemetry short_one = t;
  short_one.mutable_estimate_covariance()->RemoveLast();
  EXPECT_FALSE(gui::ReadEstimation(short_one).covariance.has_value());
  proto::Telemetry nan_pose = t;
  nan_pose.mutable_dead_reckoned()->set_x_m(std::nan(""));
  EXPECT_FALSE(gui::ReadEstimation(nan_pose).dead_reckoned.has_value());
  EXPECT_TRUE(gui::ReadEstimation(nan_pose).estimate.has_value());
}

// Telemetry as the server sends it with the estimator on.
proto::Telemetry EstimatorTelemetry(const Pose2& estimate, const Pose2& dead_reckoned, const std::optional<Pose2>& truth) {
  proto::Telemetry t;
  *t.mutable_estimate() = ToProto(estimate);
  *t.mutable_dead_reckoned() = ToProto(dead_reckoned);
  if (truth) *t.mutable_ground_truth() = ToProto(*truth);
  const double covariance[9] = {0.01, 0, 0, 0, 0.004, 0, 0, 0, 0.001};
  for (double v : covariance) t.add_estimate_covariance(v);
  return t;
}

// Nothing listens on this port: the windows below only see the telemetry the tests feed them.
constexpr quint16 kNoServerPort = 1;

TEST(EstimationViewTest, ErrorPlotGetsOnePointPerNewPoseWithItsErrors) {
  gui::MainWindow window("127.0.0.1", kNoServerPort);
  struct Step {
    Pose2 estimate, dead_reckoned, truth;
  };
  const std::vector<Step> steps = {{{0.5, 3.0, 0.0}, {0.5, 3.0, 0.0}, {0.5, 3.0, 0.0}},
                                   {{0.7, 3.01, 0.0}, {0.72, 2.98, -0.02}, {0.69, 3.0, 0.0}},
                                   {{0.9, 3.02, 0.0}, {0.95, 2.93, -0.05}, {0.88, 3.03, 0.01}},
                                   {{0.9, 3.02, 0.17}, {0.95, 2.93, 0.12}, {0.88, 3.04, 0.18}}};
  for (const Step& step : steps) {
    // Telemetry repeats a pose until the rover moves or looks: one point per pose, not per message.
    for (int repeat = 0; repeat < 3; ++repeat) {
      window.ShowTelemetry(EstimatorTelemetry(step.estimate, step.dead_reckoned, step.truth));
    }
  }
  ASSERT_TRUE(window.error_plot()->showing_plot());
  const std::vector<QPointF> ekf = window.error_plot()->ekf_points();
  const std::vector<QPointF> dr = window.error_plot()->dead_reckoned_points();
  ASSERT_EQ(ekf.size(), steps.size());
  ASSERT_EQ(dr.size(), steps.size());
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const Step& s = steps[i];
    EXPECT_DOUBLE_EQ(ekf[i].x(), static_cast<double>(i + 1));
    EXPECT_NEAR(ekf[i].y(), std::hypot(s.estimate.x_m - s.truth.x_m, s.estimate.y_m - s.truth.y_m), 1e-12) << i;
    EXPECT_DOUBLE_EQ(dr[i].x(), static_cast<double>(i + 1));
    EXPECT_NEAR(dr[i].y(), std::hypot(s.dead_reckoned.x_m - s.truth.x_m, s.dead_reckoned.y_m - s.truth.y_m), 1e-12) << i;
  }
  EXPECT_EQ(window.map_view()->dead_reckoned_track_length(), 3u);  // the last step turns in place
  // Telemetry without the truth afterwards adds nothing and keeps what was plotted.
  window.ShowTelemetry(EstimatorTelemetry({1.5, 3.5, 0.2}, {1.6, 3.4, 0.2}, std::nullopt));
  EXPECT_TRUE(window.error_plot()->showing_plot());
  EXPECT_EQ(window.error_plot()->ekf_points().size(), steps.size());
  EXPECT_TRUE(window.map_view()->ellipse().has_value());
}

TEST(EstimationViewTest, WithoutGroundTruthThePlotSaysSoAndPlotsNothing) {
  gui::MainWindow window("127.0.0.1", kNoServerPort);
  window.ShowTelemetry(EstimatorTelemetry({1, 3, 0}, {1.1, 3, 0}, std::nullopt));
  window.ShowTelemetry(EstimatorTelemetry({1.2, 3, 0}, {1.3, 3, 0}, std::nullopt));
  EXPECT_FALSE(window.error_plot()->showing_plot());
  EXPECT_TRUE(window.error_plot()->ekf_points().empty());
  EXPECT_EQ(window.map_view()->dead_reckoned_track_length(), 2u);
}

TEST(EstimationViewTest, RegistrationLineSaysFusedOrRefusedWithTheTotals) {
  gui::MainWindow window("127.0.0.1", kNoServerPort);
  proto::Telemetry t = EstimatorTelemetry({1, 3, 0}, {1, 3, 0}, std::nullopt);
  t.mutable_registration()->set_summary("first map: nothing to register against");
  window.ShowTelemetry(t);
  EXPECT_TRUE(window.registration_label()->text().startsWith("registration: none yet")) << window.registration_label()->text().toStdString();

  proto::RegistrationStatus* r = t.mutable_registration();
  r->set_registered(true);
  r->set_fused(true);
  r->set_time_ms(2.5);
  r->set_summary("registered 512 pairs in 6 iterations, residual 3.0 mm: moved 0.200 m, 0.00 deg");
  r->set_accepted_total(4);
  r->set_refused_total(1);
  window.ShowTelemetry(t);
  QString text = window.registration_label()->text();
  EXPECT_TRUE(text.startsWith("registration fused (2.5 ms): registered 512 pairs")) << text.toStdString();
  EXPECT_TRUE(text.endsWith("accepted 4, refused 1")) << text.toStdString();

  r->set_fused(false);
  r->set_summary("registration refused: 12 pairs, fewer than 50");
  r->set_accepted_total(4);
  r->set_refused_total(2);
  window.ShowTelemetry(t);
  text = window.registration_label()->text();
  EXPECT_TRUE(text.startsWith("registration refused (2.5 ms): 12 pairs, fewer than 50")) << text.toStdString();
  EXPECT_TRUE(text.endsWith("accepted 4, refused 2")) << text.toStdString();

  t.clear_estimate_covariance();
  window.ShowTelemetry(t);
  EXPECT_TRUE(window.registration_label()->text().startsWith("no estimator")) << window.registration_label()->text().toStdString();
}

// The thesis's roaming yard, with a look after every motion so the estimator registers.
proto::RoverConfig YardConfig() {
  proto::RoverConfig config = testing::TestConfig();
  config.mutable_sim()->set_world_file(std::string(ROVER_SOURCE_DIR) + "/deploy/worlds/roaming_yard.textproto");
  config.mutable_perception()->set_look_after_motion(true);
  return config;
}

TEST(EstimationViewTest, AgainstAServerTheConsoleShowsTracksErrorsAndTheRegistration) {
  testing::LoopbackServer server(YardConfig());
  gui::MainWindow window("127.0.0.1", server.port());
  window.show();
  ASSERT_TRUE(ProcessUntil([&] { return window.map_view()->track_length() > 0; }, 10.0));
  ASSERT_TRUE(window.map_view()->ellipse().has_value()) << "the server's estimator sent no covariance";
  for (int i = 0; i < 2; ++i) {
    proto::Command drive;
    drive.mutable_drive_forward()->set_distance_m(0.4);
    const quint32 sequence = window.routines()->Request(drive, "drive 0.4 m");
    ASSERT_NE(sequence, 0u);
    ASSERT_TRUE(ProcessUntil([&] { return window.routines()->StateOf(sequence) == "COMPLETED"; }, 20.0))
        << window.routines()->StateOf(sequence).toStdString();
  }
  // The second look registers against the first: fused or refused, the line says which.
  auto registered = [&] {
    const QString text = window.registration_label()->text();
    return text.startsWith("registration fused") || text.startsWith("registration refused");
  };
  ASSERT_TRUE(ProcessUntil(registered, 20.0))
      << window.registration_label()->text().toStdString();
  ASSERT_TRUE(ProcessUntil([&] { return window.map_view()->dead_reckoned_track_length() >= 2; }, 5.0));
  EXPECT_TRUE(window.error_plot()->showing_plot());
  EXPECT_GE(window.error_plot()->ekf_points().size(), 2u);
  EXPECT_EQ(window.error_plot()->ekf_points().size(), window.error_plot()->dead_reckoned_points().size());
}

}  // namespace
}  // namespace rover
