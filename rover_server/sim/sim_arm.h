#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "common/geometry/pose2.h"
#include "common/kinematics/micro_arm_kinematics.h"
#include "common/status/status.h"
#include "proto/sim_physics.pb.h"
#include "rover_server/hardware/arm.h"
#include "rover_server/hardware/ground_truth.h"
#include "rover_server/sim/excavation_map.h"
#include "rover_server/sim/sample_cache.h"
#include "rover_server/sim/sim_arm_options.h"
#include "rover_server/sim/sim_clock.h"
#include "rover_server/sim/sim_faults.h"
#include "rover_server/sim/sim_instrument_tray.h"
#include "rover_server/sim/sim_rover_pose.h"
#include "rover_server/sim/world.h"

namespace rover {

// MicroArm-I on the simulated rover (thesis 2.1.2, 2.2.2, 2.2.3, appendix A).
//
// A move is coordinated: all joints arrive together on a straight line in joint space, the
// slowest at its motor's speed limit and none faster than its own; it runs in steps of at most
// options.step_s simulated seconds that advance the SimClock (and wait on the wall clock when it
// asks); Stop() from any thread ends a move between steps. True joint angles stay within their
// mechanical limits. The encoders read the true angle plus an unknown power-up offset, so the arm
// knows where it is only after homing on its IR sensors, which read true inside a window of
// about 2 deg around home (each window's centre off nominal by up to 0.5 deg).
//
// Contacts come from the world at the tool points in the world frame, T_world_rover x
// T_rover_arm0 x FK: rocks are rigid (a move that would push a tool point deeper into one stalls
// at contact with the motors' stall load on the tip), the ground is rigid to the blunt tools
// (abrader, camera, wrist) and soil to the scoop, which cuts it: resistance = depth below the
// surrounding surface x (base + coefficient x hardness), hardness = 1 - softness, opposing the
// scoop's motion, and the motion stalls when a joint would exceed its torque limit; "depth" blends
// the burial with the height of the soil face ahead of the scoop (soil_burial_fraction), so a
// shallow pass on a trench floor is easier than a deep bite. The abrader's head is sprung: against
// rock or ground it pushes back spring x compression until the spring's travel is used up, then
// the contact is rigid. The cut soil is tracked (ExcavationMap). The last contact force stays on
// the tip after a move ends: the motors are not backdrivable, so the preload is locked in until
// the next move.
//
// Strain gauges at the root of links 2 and 3 read the bending the tip force puts there: joint
// torques tau = J^T F (J the tool point's positional Jacobian), tau_2 and tau_3 being the bending
// moments about the pitch axes at the links' roots, times a gain, plus noise, saturated.
//
// Closing the gripper-scoop collects a sample rock lying in its mouth: within grasp_tolerance_m
// of the line from the end effector's centre to the closed jaw tip, small enough, and with the
// jaw open wide enough to have taken it in. The rock leaves the SimWorld. Opening the jaw with
// the mouth over the cache's opening deposits it, unless the cache is full: then the jaw stays
// shut on it and the call fails with the reason. Opening anywhere else drops it (see
// DroppedSampleIds). Only the open jaw's tip is a contact point of the scoop; the mouth line may
// pass into soil and around a sample, as a clamshell's does.
//
// Not modelled: the arm hitting the rover's own body, gravity sag of the links, and the arm
// blocking the drive (the drive's footprint does not include it).
//
// Threads: every method is safe from any thread, but SimWorld itself is not synchronized, and
// collecting a sample changes it; the drive, the arm and the cameras are meant to be driven from
// the one command thread (as main.cc's executor does), with only reads (ReadJoints, strain,
// home sensors, TruePose) and Stop() from others.
class SimArm : public ArmInterface, public StrainGaugeInterface, public HomeSensorInterface {
 public:
  // `world` (a collected sample is removed from it) and `clock` must outlive the arm; `options`
  // must have passed ValidateSimArmOptions(). The arm starts at its home pose.
  SimArm(SimWorld* world, SimClock* clock, RoverPoseProvider T_world_rover,
         const proto::SimArmOptions& options);

  // Called (on the arm's thread, no arm lock held) after a grasp took a sample rock out of the
  // world, so whoever renders the world can rebuild its scene: SimRover rebuilds the cameras'.
  void SetOnRockRemoved(std::function<void()> on_rock_removed) { on_rock_removed_ = std::move(on_rock_removed); }

  ArmMotionResult MoveTo(const JointAngles& target_rad) override;  // encoder angles
  JointAngles ReadJoints() const override;                         // encoder angles
  void Stop() override;
  Status SetGripperOpen(bool open) override;
  Status SetAbraderOn(bool on) override;
  StatusOr<cv::Mat> CaptureMicroImage() override;  // CV_8UC3, a close-up of what the camera faces
  std::array<double, 2> ReadMicrostrain() const override;
  std::array<bool, kArmJoints> ReadHomeSensors() const override;

  // The simulator's truth, for tests, evaluation and the operators' 3D view; never the autonomy's.
  JointAngles TrueJoints() const;
  JointAngles EncoderOffsetsRad() const;  // encoder reading minus true angle
  const MicroArmKinematics& kinematics() const { return kinematics_; }
  Eigen::Isometry3d T_rover_arm0() const { return T_rover_arm0_; }
  Eigen::Isometry3d T_world_arm0() const;
  ToolPose ToolInWorld(ArmTool tool) const;
  Eigen::Vector3d TipForceWorldN() const;
  std::array<double, kArmJoints> JointTorquesNm() const;
  // The soil surface with the digging: ground height minus the excavation.
  double SoilSurfaceZ(double x_m, double y_m) const;
  double ExcavatedVolumeM3() const;
  SampleCache cache() const;
  std::optional<std::uint32_t> HeldSampleId() const;
  // Samples opened away from the cache: dropped. SimWorld cannot take a rock back, so they are
  // gone from the world; listed here so nothing disappears silently.
  std::vector<std::uint32_t> DroppedSampleIds() const;
  bool abrader_on() const;
  // Rocks the abrader was switched on against (its face within 3 mm of the rock).
  std::vector<std::uint32_t> AbradedRockIds() const;
  // The injected faults it obeys (arm-encoder: one encoder reads off by a fixed angle, so motions
  // land off by it too); null: none. Must outlive the arm.
  void SetFaults(const SimFaults* faults) { faults_ = faults; }

 private:
  struct Probe {
    ArmTool tool;  // kGripperScoop for the jaw tip; the wrist is handled as a blunt point
    bool is_wrist = false;
  };
  struct Contact {
    bool blocked = false;
    std::string why;
    Eigen::Vector3d force_world_n = Eigen::Vector3d::Zero();
    std::array<double, kArmJoints> torque_nm{};
  };

  // Moves the true joints to `target_true` (already inside the limits); joint 5 does not close
  // past a held sample. MoveLocked expects motion_mutex_ held and the Stop() generation of the
  // call that started the motion.
  ArmMotionResult MoveTrue(JointAngles target_true, const std::string& limit_fault);
  ArmMotionResult MoveLocked(JointAngles target_true, const std::string& limit_fault,
                             unsigned generation);
  // What the step from q to q_next meets, with T_world_arm0 fixed for the move.
  Contact Evaluate(const JointAngles& q, const JointAngles& q_next,
                   const Eigen::Isometry3d& T_world_arm0) const;
  std::array<double, kArmJoints> Torques(const JointAngles& q, const Eigen::Vector3d& p_frame4_m,
                                         bool jaw_point, const Eigen::Vector3d& force_arm0_n) const;
  Eigen::Vector3d PointInFrame4(const Probe& probe, double theta5_rad) const;
  // The scoop's mouth (end-effector centre to closed jaw tip), world frame.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> MouthWorld(const JointAngles& q) const;
  JointAngles Encoder(const JointAngles& q_true) const;
  double FaultOffsetRad(int joint) const;  // the injected encoder error of joint 0-4

  SimWorld* world_;
  SimClock* clock_;
  RoverPoseProvider T_world_rover_;
  proto::SimArmOptions options_;
  MicroArmKinematics kinematics_;
  Eigen::Isometry3d T_rover_arm0_;
  JointAngles offset_rad_{};      // encoder - true
  JointAngles home_center_rad_{}; // each home sensor's true window centre

  std::mutex motion_mutex_;  // one motion at a time
  mutable std::mutex mutex_;
  JointAngles q_true_{};
  Eigen::Vector3d force_world_n_ = Eigen::Vector3d::Zero();
  std::array<double, kArmJoints> torque_nm_{};
  ExcavationMap excavation_;
  SampleCache cache_;
  std::optional<RockModel> held_;
  double jaw_floor_rad_ = 0.0;  // joint 5 cannot close past a held sample
  std::vector<std::uint32_t> dropped_;
  bool abrader_on_ = false;
  std::vector<std::uint32_t> abraded_;
  mutable std::mt19937_64 noise_rng_;
  std::mt19937_64 image_rng_;

  std::function<void()> on_rock_removed_;
  std::atomic<unsigned> stop_generation_{0};
  const SimFaults* faults_ = nullptr;
};

}  // namespace rover
