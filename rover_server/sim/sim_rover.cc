#include "rover_server/sim/sim_rover.h"

#include <filesystem>

#include "rover_server/sim/kinematic_drive.h"
#include "rover_server/sim/render_scene.h"

namespace rover {

proto::RoverConfig SimRover::DefaultConfig() {
  proto::RoverConfig config;
  *config.mutable_sim_drive() = DefaultSimDriveOptions();
  // sim_arm stays empty: Create resolves it over DefaultSimArmOptions(), so that a file's joint
  // table (deploy/config/sim_arm.textproto lists all five) replaces the default one.
  *config.mutable_sim_stereo() = DefaultSimStereoOptions();
  *config.mutable_sim_sky() = DefaultSimSkyCameraOptions();
  return config;
}

StatusOr<std::unique_ptr<SimRover>> SimRover::Create(const proto::RoverConfig& config, const std::string& deploy_dir) {
  std::filesystem::path world_path(config.sim().world_file());
  if (world_path.is_relative()) world_path = std::filesystem::path(deploy_dir) / world_path;
  StatusOr<SimWorld> world = SimWorld::LoadFile(world_path.string());
  if (!world.ok()) return world.status();
  return Create(config, std::move(world).value(), world_path.string());
}

StatusOr<std::unique_ptr<SimRover>> SimRover::Create(const proto::RoverConfig& config, SimWorld world,
                                                     const std::string& world_name) {
  std::unique_ptr<SimRover> rover(new SimRover());
  const auto& sim = config.sim();
  rover->world_path_ = world_name;
  rover->world_ = std::make_unique<SimWorld>(std::move(world));
  rover->clock_ = std::make_unique<SimClock>(sim.real_time_factor());
  proto::SimFaultOptions fault_options = DefaultSimFaultOptions();
  fault_options.MergeFrom(sim.faults());
  if (Status s = ValidateSimFaultOptions(fault_options); !s.ok()) return s;
  rover->faults_ = std::make_unique<SimFaults>(fault_options);

  proto::SimDriveOptions drive_options = config.sim_drive();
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
    real->SetFaults(rover->faults_.get());
    rover->truth_ = real.get();
    rover->drive_ = std::move(real);
  }

  proto::SimArmOptions arm_options = ResolveSimArmOptions(config.sim_arm());
  arm_options.set_seed(sim.seed() + 1);
  if (Status s = ValidateSimArmOptions(arm_options); !s.ok()) return Status::Error("sim_arm: " + s.message());
  const RoverPoseProvider pose = FollowTruePose(rover->world_.get(), rover->truth_);
  rover->arm_ = std::make_unique<SimArm>(rover->world_.get(), rover->clock_.get(), pose, arm_options);
  rover->arm_->SetFaults(rover->faults_.get());
  rover->tray_ = std::make_unique<SimInstrumentTray>(rover->world_.get(), rover->clock_.get(), pose, arm_options);

  // Cameras: both render the one scene of the yard.
  proto::SimStereoOptions stereo_options = config.sim_stereo();
  stereo_options.set_noise_seed(sim.seed() + 2);
  auto renderer = StereoRenderer::Create(*rover->world_, stereo_options);
  if (!renderer.ok()) return Status::Error("sim_stereo: " + renderer.status().message());
  rover->renderer_ = std::move(renderer).value();
  GroundTruthInterface* truth = rover->truth_;
  rover->stereo_ = std::make_unique<SimStereoCamera>(
      *rover->world_, rover->renderer_, [truth] { return truth->TruePose().value_or(Pose2{}); }, *rover->clock_);
  rover->stereo_->SetFaults(rover->faults_.get());
  proto::SimSkyCameraOptions sky_options = config.sim_sky();
  sky_options.set_noise_seed(sim.seed() + 3);
  auto sky = SimSkyCamera::Create(*rover->world_, rover->renderer_->shared_scene(), sky_options,
                                  [truth] { return truth->TruePose(); });
  if (!sky.ok()) return Status::Error("sim_sky: " + sky.status().message());
  rover->sky_ = std::move(sky).value();
  // A sample the arm takes leaves the world; both cameras must stop seeing it.
  SimWorld* yard = rover->world_.get();
  std::shared_ptr<RenderScene> scene = rover->renderer_->shared_scene();
  rover->arm_->SetOnRockRemoved([yard, scene] { scene->RebuildRocks(*yard); });

  RoverHardware& hw = rover->hardware_;
  hw.stereo = rover->stereo_.get();
  hw.sky = rover->sky_.get();
  hw.clock = rover->clock_.get();
  hw.drive = rover->drive_.get();
  hw.ground_truth = rover->truth_;
  hw.arm = rover->arm_.get();
  hw.strain = rover->arm_.get();
  hw.home = rover->arm_.get();
  hw.tray = rover->tray_.get();
  hw.faults = rover->faults_.get();
  return rover;
}

}  // namespace rover
