#pragma once

#include <memory>
#include <string>

#include "common/status/status.h"
#include "proto/options.pb.h"
#include "rover_server/hardware/rover_hardware.h"
#include "rover_server/sim/sim_arm.h"
#include "rover_server/sim/sim_clock.h"
#include "rover_server/sim/sim_drive.h"
#include "rover_server/sim/sim_faults.h"
#include "rover_server/sim/sim_sky_camera.h"
#include "rover_server/sim/sim_stereo_camera.h"
#include "rover_server/sim/stereo_renderer.h"
#include "rover_server/sim/world.h"

namespace rover {

// The simulated Mars yard assembled from a RoverConfig: the world, simulated time, the slipping
// drive, MicroArm-I with its gauges and home sensors, the instrument tray, the navigation stereo
// cameras and the sky camera, exposed as the hardware the autonomy drives. One place builds it so
// the server, tests and tools agree.
class SimRover {
 public:
  // A RoverConfig holding the simulator parts' documented defaults; text files merge over it.
  static proto::RoverConfig DefaultConfig();

  // `deploy_dir` resolves a relative sim.world_file. Errors name the file and the problem.
  static StatusOr<std::unique_ptr<SimRover>> Create(const proto::RoverConfig& config, const std::string& deploy_dir);
  // On a world already built (an evaluation's seeded fill); `world_name` names it in logs.
  static StatusOr<std::unique_ptr<SimRover>> Create(const proto::RoverConfig& config, SimWorld world,
                                                    const std::string& world_name);

  RoverHardware& hardware() { return hardware_; }
  SimWorld& world() { return *world_; }
  SimClock& clock() { return *clock_; }
  DriveInterface& drive() { return *drive_; }
  SimArm& arm() { return *arm_; }
  SimStereoCamera& stereo() { return *stereo_; }
  SimSkyCamera& sky() { return *sky_; }
  SimFaults& faults() { return *faults_; }
  // The rig the cameras really have (the simulator's truth; the autonomy uses a calibration).
  const StereoRig& true_rig() const { return stereo_->rig(); }
  Pose2 start_pose() const { return world_->start_pose(); }
  const std::string& world_path() const { return world_path_; }

 private:
  SimRover() = default;
  std::string world_path_;
  std::unique_ptr<SimWorld> world_;
  std::unique_ptr<SimClock> clock_;
  std::unique_ptr<SimFaults> faults_;  // before the parts that read it
  std::unique_ptr<DriveInterface> drive_;
  GroundTruthInterface* truth_ = nullptr;
  std::unique_ptr<SimArm> arm_;
  std::unique_ptr<SimInstrumentTray> tray_;
  std::shared_ptr<StereoRenderer> renderer_;
  std::unique_ptr<SimStereoCamera> stereo_;
  std::unique_ptr<SimSkyCamera> sky_;
  RoverHardware hardware_;
};

}  // namespace rover
