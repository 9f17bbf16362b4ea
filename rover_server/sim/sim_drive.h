#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <random>
#include <vector>

#include "common/geometry/pose2.h"
#include "common/status/status.h"
#include "proto/sim_physics.pb.h"
#include "rover_server/hardware/drive.h"
#include "rover_server/hardware/ground_truth.h"
#include "rover_server/sim/sim_clock.h"
#include "rover_server/sim/sim_faults.h"
#include "rover_server/sim/world.h"

namespace rover {

// The defaults, chosen so that dead reckoning on a thesis-like roaming run in the roaming yard is
// off by about as much as the thesis measured (table 4.1). Parameters and the statistics they
// give are documented in sim_drive.cc.
proto::SimDriveOptions DefaultSimDriveOptions();
// Checks every range once; the reason names the field.
Status ValidateSimDriveOptions(const proto::SimDriveOptions& options);

// What happened under the wheels, for evaluations and logs; not part of the hardware seam.
struct SimDriveStats {
  int moves = 0;
  int collisions = 0;   // motions ended by a rock the rover cannot climb, or the yard's wall
  int rock_climbs = 0;  // a wheel meeting a climbable rock
  int snags = 0;        // ... of which the rock lodged in the wheel
};

// LSR's skid-steered drive on the simulated yard. The true motion differs from the command the way
// soft soil and rocks make it differ (thesis 3.3.2, 5.5.1): longitudinal slip growing with the
// softness under each side, heading drift while driving straight, under-rotation of turns in
// place (worse in soft soil), yaw kicks from climbing low rocks and, now and then, a rock lodging
// in an open wheel that stops the motion. Rocks taller than the climb limit and the yard's edge
// are walls: a motion that would carry a wheel or the body into one ends at contact with
// collided = true; the rover never passes through. Rocks lower than the body's clearance pass
// beneath it (straddled) unless a wheel meets them.
//
// DriveResult reports odometry, commanded rate x time run, not the truth: the gap is what the
// estimator must close. TruePose() is the truth.
//
// Not modelled: slope-dependent slip and sinkage, the body's 3D attitude (the body model's
// PoseOnTerrain gives it from the planar pose), and the arm: the footprint is body and wheels.
//
// Deterministic: the same seed, world, start and sequence of calls give the same poses. Motions
// integrate in steps of at most options.step_s simulated seconds, check Stop() between steps, and
// wait on the wall clock when the SimClock's real-time factor is positive.
class SimDrive : public DriveInterface, public GroundTruthInterface {
 public:
  // `world` and `clock` must outlive the drive; the world is only read. `options` must have
  // passed ValidateSimDriveOptions().
  SimDrive(const SimWorld* world, SimClock* clock, const proto::SimDriveOptions& options,
           const Pose2& start);
  // Starts at the world's start pose.
  SimDrive(const SimWorld* world, SimClock* clock, const proto::SimDriveOptions& options);

  DriveResult Forward(double duration_s) override;
  DriveResult Backward(double duration_s) override;
  DriveResult TurnInPlace(double duration_s, TurnDirection direction) override;
  void Stop() override;
  double NominalSpeedMPerS() const override;
  double NominalTurnRateRadPerS() const override;

  std::optional<Pose2> TruePose() const override;

  // Puts the rover somewhere (scenario set-up, tests); never used by the autonomy.
  void SetTruePose(const Pose2& pose);
  // True when a rover at `pose` would touch a rock it cannot climb or cross the yard's edge.
  bool WouldCollideAt(const Pose2& pose) const;
  // True when a rock taller than the climb limit, or the yard's edge, lies in the corridor the
  // rover would sweep driving `lookahead_m` straight ahead, widened by `side_margin_m` each side:
  // the thesis's reactive rule (3.2) with a perfect detector, for evaluations that must not
  // depend on perception. Unlike WouldCollideAt it also flags rocks the body could straddle, as
  // the thesis's avoidance did.
  bool ObstacleAhead(const Pose2& pose, double lookahead_m, double side_margin_m = 0.0) const;
  SimDriveStats stats() const;
  const proto::SimDriveOptions& options() const { return options_; }
  // The injected faults it obeys (stuck-wheel, soft-soil), read at the start of each motion;
  // null: none. Must outlive the drive.
  void SetFaults(const SimFaults* faults) { faults_ = faults; }

 private:
  static constexpr int kWheels = 6;  // 0-2 left (front, middle, rear), 3-5 right

  struct Contacts {
    std::vector<std::uint32_t> blocking;  // rocks a wheel or the body may not enter; 0 = the wall
    // Climbable rocks each wheel touches, and the tallest one's height above the ground.
    std::array<std::vector<std::uint32_t>, kWheels> climbing;
    std::array<double, kWheels> climb_height_m{};
  };

  // Per-move random draws, always the same number, so one move's outcome does not shift the
  // stream for the next.
  struct MoveDraws {
    double slip_common = 0.0, slip_left = 0.0, slip_right = 0.0;
    double drift_rad_per_m = 0.0, turn_slip = 0.0, creep_x = 0.0, creep_y = 0.0;
  };

  // forward_sign: +1 forward, -1 backward, 0 turning; turn_sign: +1 left, -1 right.
  DriveResult Move(double duration_s, int forward_sign, int turn_sign);
  Contacts Probe(const Pose2& pose) const;
  // A step may not add a blocking contact the pose it starts from does not already have.
  static bool AddsBlocking(const Contacts& from, const Contacts& to);
  // Starts the effects of wheels meeting rocks they were not on before.
  void MeetRocks(const Contacts& before, const Contacts& after, double remaining_s);
  double SideSoftness(const Pose2& pose, bool left) const;

  const SimWorld* world_;
  SimClock* clock_;
  proto::SimDriveOptions options_;
  std::array<Eigen::Vector2d, kWheels> wheel_xy_m_;  // body frame

  std::mutex move_mutex_;  // one motion at a time
  mutable std::mutex pose_mutex_;
  Pose2 pose_;
  SimDriveStats stats_;

  // Motion state, touched only under move_mutex_ (or by SetTruePose).
  std::mt19937_64 rng_;
  Contacts contacts_;
  double kick_remaining_rad_ = 0.0;  // yaw kick still to apply, at kKickRateRadPerS
  double snag_remaining_s_ = 0.0;
  double snag_rate_rad_per_s_ = 0.0;

  std::atomic<unsigned> stop_generation_{0};
  const SimFaults* faults_ = nullptr;
};

}  // namespace rover
