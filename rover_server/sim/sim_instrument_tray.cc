#include "rover_server/sim/sim_instrument_tray.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>

#include "common/geometry/pose2.h"

namespace rover {
namespace {

std::string Deg(double rad) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", RadToDeg(rad));
  return buf;
}

}  // namespace

SimInstrumentTray::SimInstrumentTray(const SimWorld* world, SimClock* clock,
                                     RoverPoseProvider T_world_rover, const proto::SimArmOptions& options)
    : world_(world), clock_(clock), T_world_rover_(std::move(T_world_rover)), options_(options) {}

Eigen::Vector3d SimInstrumentTray::PadInRover(double a) const {
  return {options_.tray_pivot_x_m() - options_.tray_link_m() * std::cos(a), 0.0,
          options_.tray_pivot_z_m() - options_.tray_link_m() * std::sin(a)};
}

double SimInstrumentTray::AngleRad() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return angle_rad_;
}

std::optional<std::uint32_t> SimInstrumentTray::ContactId() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return contact_;
}

double SimInstrumentTray::Clearance(double a, const Eigen::Isometry3d& T_world_rover,
                                    std::uint32_t* what) const {
  const Eigen::Vector3d pad = T_world_rover * PadInRover(a);
  double highest = -std::numeric_limits<double>::infinity();
  constexpr int kRim = 6;
  for (int k = 0; k <= kRim; ++k) {
    double x = pad.x(), y = pad.y();
    if (k > 0) {
      const double b = 2.0 * kPi * k / kRim;
      x += options_.tray_pad_radius_m() * std::cos(b);
      y += options_.tray_pad_radius_m() * std::sin(b);
    }
    std::uint32_t id = 0;
    const double z = world_->SurfaceHeight(x, y, &id);
    if (z > highest) {
      highest = z;
      *what = id;
    }
  }
  return pad.z() - highest;
}

StatusOr<bool> SimInstrumentTray::MoveTo(double angle_rad) {
  const double max = DegToRad(options_.tray_max_deg());
  if (!std::isfinite(angle_rad) || angle_rad < 0.0 || angle_rad > max) {
    return Status::Error("instrument tray: angle must be in [0, " + Deg(max) + "] deg");
  }
  const Eigen::Isometry3d T = T_world_rover_();
  const double speed = DegToRad(options_.tray_speed_deg_per_s());
  const double dt = options_.step_s();
  const double pace = clock_->real_time_factor();
  double a = AngleRad();
  std::uint32_t what = 0;
  double clearance = Clearance(a, T, &what);
  bool pressed = false;
  while (std::abs(angle_rad - a) > 1e-12 && !pressed) {
    double next = a + std::clamp(angle_rad - a, -speed * dt, speed * dt);
    std::uint32_t next_what = 0;
    double next_clearance = Clearance(next, T, &next_what);
    if (next_clearance < 0.0 && next_clearance < clearance) {
      // It would press into the surface: close in on the contact and stop there.
      double lo = a, hi = next;
      for (int k = 0; k < 12; ++k) {
        const double mid = 0.5 * (lo + hi);
        std::uint32_t mid_what = 0;
        (Clearance(mid, T, &mid_what) < 0.0 ? hi : lo) = mid;
      }
      next = lo;
      next_clearance = Clearance(next, T, &next_what);
      (void)Clearance(hi, T, &next_what);  // what it touches
      pressed = true;
    }
    const double step_time = std::abs(next - a) / speed;
    if (pace > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(step_time / pace));
    clock_->Advance(step_time);
    a = next;
    clearance = next_clearance;
    what = next_what;
    std::lock_guard<std::mutex> lock(mutex_);
    angle_rad_ = a;
  }
  const bool touching = pressed || clearance <= 0.0;
  std::lock_guard<std::mutex> lock(mutex_);
  contact_ = touching ? std::optional<std::uint32_t>(what) : std::nullopt;
  return touching;
}

}  // namespace rover
