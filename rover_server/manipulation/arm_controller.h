#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/kinematics/micro_arm_ik.h"
#include "common/kinematics/micro_arm_kinematics.h"
#include "common/status/status.h"
#include "proto/manipulation.pb.h"
#include "rover_server/hardware/arm.h"
#include "rover_server/hardware/clock.h"
#include "rover_server/hardware/drive.h"
#include "rover_server/manipulation/cache_model.h"
#include "rover_server/manipulation/tip_force.h"

namespace rover {

// The devices the arm's autonomy uses. Non-owning; arm, strain, home and clock are required, the
// tray and drive only by the instrument deployment.
struct ArmDevices {
  ArmInterface* arm = nullptr;
  StrainGaugeInterface* strain = nullptr;
  HomeSensorInterface* home = nullptr;
  InstrumentTrayInterface* tray = nullptr;
  DriveInterface* drive = nullptr;
  ClockInterface* clock = nullptr;
};

// Why an arm action did not do what was asked. kRefused and kUnreachable leave the arm where it
// was; the rest may have moved it.
enum class ArmErrorKind {
  kNone = 0,
  kRefused,      // bad input: not finite, under the body, no room in the cache, ...
  kUnreachable,  // no inverse-kinematics solution inside the joint limits
  kNotHomed,     // the encoders' offsets are unknown
  kHardware,     // the arm reported a fault (a stall, a limit, a device error)
  kStrain,       // a link's strain went over its limit; the routine stopped
  kStopped,      // cancelled, or Stop() from elsewhere
  kFailed,       // done as asked, but it did not work (a grasp that caught nothing)
};

struct ArmStatus {
  ArmErrorKind kind = ArmErrorKind::kNone;
  std::string message;
  bool ok() const { return kind == ArmErrorKind::kNone; }
  static ArmStatus Ok() { return {}; }
  static ArmStatus Error(ArmErrorKind kind, std::string message) { return {kind, std::move(message)}; }
};

// Progress and cancellation as a routine sees them, and where a routine that drives reports each
// motion (so the pose estimate follows); all optional.
struct RoutineControl {
  std::function<void(double fraction)> progress;
  std::function<bool()> cancelled;
  std::function<void(const DriveResult& motion)> odometry;
  bool Cancelled() const { return cancelled && cancelled(); }
  void Progress(double fraction) const {
    if (progress) progress(fraction);
  }
};

// A rover-frame point as the wire carries it (telemetry, results).
proto::Point3 ToPoint(const Eigen::Vector3d& p);

// MicroArm-I as the autonomy drives it: homing on the IR sensors (thesis 2.2.3), joint angles
// from encoders less the homing offsets, the hand-eye transform that puts the arm's base in the
// rover frame the stereo cameras measure in, inverse kinematics with the joint limits, moves that
// refuse (without moving) what they cannot reach, strain watched after every move, the tip force
// from the gauges (thesis 2.2.2), and the sample cache's fill. Routines (routines.h) are built
// on it. Moves come from one thread at a time (the command executor's); the queries and
// Telemetry() are safe from any thread.
class ArmController {
 public:
  // `options` must have passed ValidateManipulationOptions().
  ArmController(const ArmDevices& devices, const proto::ManipulationOptions& options);

  const proto::ManipulationOptions& options() const { return options_; }
  const MicroArmKinematics& kinematics() const { return kinematics_; }
  const MicroArmIk& ik() const { return ik_; }
  const ArmDevices& devices() const { return devices_; }
  CacheModel& cache() { return cache_; }
  const CacheModel& cache() const { return cache_; }

  // Sweeps each joint through its IR window, takes the window's centre as the nominal home angle,
  // and stows. Without it the encoders are off by their power-up error and nothing else moves.
  ArmStatus Home(const RoutineControl& control);
  bool homed() const { return homed_.load(); }
  MicroArmJoints EncoderOffsetsRad() const;
  // Takes homing's offsets from an earlier run of the server instead of homing again. The caller
  // checks first that the encoders did not lose count in between (a power cycle resets them).
  void RestoreHoming(const MicroArmJoints& offsets_rad);

  // The hand-eye transform: appendix A's frame 0 in the rover frame.
  Eigen::Isometry3d T_rover_arm0() const;
  void SetHandEye(const Eigen::Isometry3d& T_rover_arm0);

  MicroArmJoints JointsRad() const;  // encoders less the homing offsets
  ToolPose ToolInRover(ArmTool tool) const;
  ToolPose ToolInRover(ArmTool tool, const MicroArmJoints& q_rad) const;
  std::array<double, 2> ReadMicrostrain() const;
  // Force on the tool in the rover frame (in the arm's plane; see tip_force.h).
  TipForceEstimate TipForceRover(ArmTool tool) const;

  // Joint angles putting `tool` at a rover-frame point working along `pointing_rover`, or the
  // reason there are none. Nothing moves.
  StatusOr<MicroArmJoints> Solve(ArmTool tool, const Eigen::Vector3d& p_rover_m, const Eigen::Vector3d& pointing_rover,
                                 double theta5_rad) const;

  // The working direction closest to straight down (tilted in the arm's plane by at most the
  // options' max_tilt_deg) with which `tool` reaches every one of `points_rover_m`; the reason
  // when none does.
  // With `along_m` set, each point is taken that far along the candidate pointing (a reference point
  // on the tool's axis other than the tool point itself).
  StatusOr<Eigen::Vector3d> DownwardPointing(ArmTool tool, const std::vector<Eigen::Vector3d>& points_rover_m,
                                             double theta5_rad, double along_m = 0.0) const;

  // A coordinated joint move. Refuses targets outside the limits; after the move checks the
  // gauges against their limit.
  ArmStatus MoveJoints(const MicroArmJoints& q_rad, const RoutineControl& control);
  ArmStatus MoveTool(ArmTool tool, const Eigen::Vector3d& p_rover_m, const Eigen::Vector3d& pointing_rover,
                     double theta5_rad, const RoutineControl& control);
  // The tool along a straight line from where it is, in steps of at most `step_m` (the whole path is
  // solved before anything moves). After each step `stop_when` (if any) may end it early, which is
  // success with *stopped_early set.
  ArmStatus MoveToolLinear(ArmTool tool, const Eigen::Vector3d& to_rover_m, const Eigen::Vector3d& pointing_rover,
                           double theta5_rad, double step_m, const RoutineControl& control,
                           const std::function<bool()>& stop_when = {}, bool* stopped_early = nullptr);
  // To a joint target by way of the transit height when the straight joint-space path would take
  // a tool point lower than `clearance_m` above the rover's ground plane.
  ArmStatus Transit(const MicroArmJoints& q_rad, double clearance_m, const RoutineControl& control);
  ArmStatus Stow(const RoutineControl& control);
  MicroArmJoints StowJoints() const;

  // The largest |strain| seen on either link since the last reset.
  double peak_microstrain() const;
  void ResetPeakStrain();

  // What the console shows: set by the routines, read by telemetry.
  void SetActivity(const std::string& routine, const std::string& phase);
  void SetTool(ArmTool tool);
  proto::ArmTelemetry Telemetry() const;

 private:
  ArmStatus CheckStrain();
  ArmStatus MoveEncoders(const JointAngles& target, const RoutineControl& control);
  ArmStatus HomeJoint(int joint, const RoutineControl& control);
  double MinClearanceOnPath(const MicroArmJoints& from, const MicroArmJoints& to) const;

  ArmDevices devices_;
  proto::ManipulationOptions options_;
  MicroArmKinematics kinematics_;
  MicroArmIk ik_;
  CacheModel cache_;

  mutable std::mutex mutex_;
  JointAngles offset_rad_{};  // encoder - true, as homing found it
  Eigen::Isometry3d T_rover_arm0_;
  double peak_microstrain_ = 0.0;
  std::string routine_, phase_;
  ArmTool tool_ = ArmTool::kGripperScoop;
  std::atomic<bool> homed_{false};
};

}  // namespace rover
