#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <unordered_map>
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
#include "rover_server/sim/sim_clock.h"
#include "rover_server/sim/world.h"

namespace rover {

// Defaults sized from the thesis (2.1.2, 2.2.2, 2.2.3) where it gives numbers and from the
// hardware's physics where it does not; each is justified in sim_arm.cc.
proto::SimArmOptions DefaultSimArmOptions();
// Checks every range once; the reason names the field.
Status ValidateSimArmOptions(const proto::SimArmOptions& options);

// The rover body's 3D pose now, T_world_rover (rover frame: x forward, y left, z up, origin on
// the ground under the body centre). The arm and the tray need it to put their tips in the world.
using RoverPoseProvider = std::function<Eigen::Isometry3d()>;

// T_world_rover for a rover standing at `pose` on the terrain: origin on the ground under the
// body centre, z along the terrain normal there. A stand-in for the body model's PoseOnTerrain
// (being written in rover_body.h); the yard's relief tilts the body by a few degrees at most.
Eigen::Isometry3d RoverPoseOnGround(const SimWorld& world, const Pose2& pose);
// Follows a drive's true pose on the world's terrain. Both must outlive the provider.
RoverPoseProvider FollowTruePose(const SimWorld* world, const GroundTruthInterface* truth);

// The sample cache on the front bench (thesis 2.1.1, fig. 3.24): finite volume, rocks packed at
// a fraction of it.
class SampleCache {
 public:
  SampleCache(double volume_m3, double packing_fraction);
  // Cache volume a rock of this solid volume takes up.
  double BulkVolumeM3(double solid_volume_m3) const { return solid_volume_m3 / packing_fraction_; }
  // Adds a sample, or refuses with the reason when it would not fit (nothing changes then).
  Status Deposit(std::uint32_t rock_id, double solid_volume_m3);
  double volume_m3() const { return volume_m3_; }
  double used_m3() const { return used_m3_; }
  double fraction_full() const { return used_m3_ / volume_m3_; }
  const std::vector<std::uint32_t>& sample_ids() const { return ids_; }

 private:
  double volume_m3_, packing_fraction_;
  double used_m3_ = 0.0;
  std::vector<std::uint32_t> ids_;
};

// Soil the scoop has cut away: how far the surface is lowered, on a sparse grid.
class ExcavationMap {
 public:
  explicit ExcavationMap(double cell_m) : cell_m_(cell_m) {}
  double LoweringM(double x_m, double y_m) const;
  // Lowers the soil to `z_m` (world) over a disc; returns the volume removed.
  double Cut(const SimWorld& world, double x_m, double y_m, double radius_m, double z_m);
  double removed_m3() const { return removed_m3_; }

 private:
  static std::uint64_t Key(long ix, long iy) {
    return (static_cast<std::uint64_t>(ix) << 32) ^ (static_cast<std::uint64_t>(iy) & 0xffffffffull);
  }
  double cell_m_;
  std::unordered_map<std::uint64_t, double> lowering_m_;
  double removed_m3_ = 0.0;
};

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
// the one command thread (as main.cpp's executor does), with only reads (ReadJoints, strain,
// home sensors, TruePose) and Stop() from others.
class SimArm : public ArmInterface, public StrainGaugeInterface, public HomeSensorInterface {
 public:
  // `world` (a collected sample is removed from it) and `clock` must outlive the arm; `options`
  // must have passed ValidateSimArmOptions(). The arm starts at its home pose.
  SimArm(SimWorld* world, SimClock* clock, RoverPoseProvider T_world_rover,
         const proto::SimArmOptions& options);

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

  std::atomic<unsigned> stop_generation_{0};
};

// The 4-bar instrument tray under the body (thesis 2.1.1): a parallelogram linkage, so the
// instrument keeps facing down as it swings down and forward; its pad touches whatever surface
// (ground or rock) is highest under it.
class SimInstrumentTray : public InstrumentTrayInterface {
 public:
  SimInstrumentTray(const SimWorld* world, SimClock* clock, RoverPoseProvider T_world_rover,
                    const proto::SimArmOptions& options);

  // Swings towards `angle_rad` at the tray's speed, stopping at first contact when going down.
  // Returns whether the pad is touching a surface when the motion ends.
  StatusOr<bool> MoveTo(double angle_rad) override;
  double AngleRad() const override;

  // The pad's centre in the rover frame at a linkage angle.
  Eigen::Vector3d PadInRover(double angle_rad) const;
  // What the pad last touched: a rock id, 0 for the ground, nothing when not in contact.
  std::optional<std::uint32_t> ContactId() const;

 private:
  // Highest surface under the pad minus the pad's height (<= 0: touching), and what it is.
  double Clearance(double angle_rad, const Eigen::Isometry3d& T_world_rover,
                   std::uint32_t* what) const;

  const SimWorld* world_;
  SimClock* clock_;
  RoverPoseProvider T_world_rover_;
  proto::SimArmOptions options_;
  mutable std::mutex mutex_;
  double angle_rad_ = 0.0;
  std::optional<std::uint32_t> contact_;
};

}  // namespace rover
