#include "rover_server/sim/sim_rover.h"

#include <filesystem>

#include "rover_server/sim/kinematic_drive.h"

namespace rover {

StatusOr<std::unique_ptr<SimRover>> SimRover::Create(const proto::RoverConfig& config, const std::string& deploy_dir) {
  std::unique_ptr<SimRover> rover(new SimRover());
  const auto& sim = config.sim();
  std::filesystem::path world_path(sim.world_file());
  if (world_path.is_relative()) world_path = std::filesystem::path(deploy_dir) / world_path;
  rover->world_path_ = world_path.string();
  StatusOr<SimWorld> world = SimWorld::LoadFile(rover->world_path_);
  if (!world.ok()) return world.status();
  rover->world_ = std::make_unique<SimWorld>(std::move(world).value());
  rover->clock_ = std::make_unique<SimClock>(sim.real_time_factor());

  proto::SimDriveOptions drive_options = DefaultSimDriveOptions();
  drive_options.MergeFrom(config.sim_drive());  // explicit presence: zeros merge too
  drive_options.set_seed(sim.seed());
  if (Status s = ValidateSimDriveOptions(drive_options); !s.ok()) return Status::Error("sim_drive: " + s.message());
  const Pose2 start = rover->world_->start_pose();
  if (sim.ideal_drive()) {
    auto ideal = std::make_unique<KinematicDrive>(rover->clock_.get(), drive_options.forward_speed_m_per_s(),
                                                  DegToRad(drive_options.turn_rate_deg_per_s()), start);
    rover->truth_ = ideal.get();
    rover->drive_ = std::move(ideal);
  } else {
    auto real = std::make_unique<SimDrive>(rover->world_.get(), rover->clock_.get(), drive_options, start);
    rover->truth_ = real.get();
    rover->drive_ = std::move(real);
  }

  proto::SimArmOptions arm_options = DefaultSimArmOptions();
  arm_options.MergeFrom(config.sim_arm());
  arm_options.set_seed(sim.seed() + 1);
  if (Status s = ValidateSimArmOptions(arm_options); !s.ok()) return Status::Error("sim_arm: " + s.message());
  const RoverPoseProvider pose = FollowTruePose(rover->world_.get(), rover->truth_);
  rover->arm_ = std::make_unique<SimArm>(rover->world_.get(), rover->clock_.get(), pose, arm_options);
  rover->tray_ = std::make_unique<SimInstrumentTray>(rover->world_.get(), rover->clock_.get(), pose, arm_options);

  RoverHardware& hw = rover->hardware_;
  hw.clock = rover->clock_.get();
  hw.drive = rover->drive_.get();
  hw.ground_truth = rover->truth_;
  hw.arm = rover->arm_.get();
  hw.strain = rover->arm_.get();
  hw.home = rover->arm_.get();
  hw.tray = rover->tray_.get();
  return rover;
}

}  // namespace rover
