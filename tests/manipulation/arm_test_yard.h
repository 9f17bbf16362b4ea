#pragma once

// A rover on a flat yard of its own, with the simulated arm, tray and drive behind an
// ArmController: the routines' test bench. Targets may be placed from the simulator's truth here
// (these are tests of the routines, not of locating samples).

#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "rover_server/manipulation/arm_controller.h"
#include "rover_server/manipulation/manipulation_options.h"
#include "rover_server/manipulation/routines.h"
#include "rover_server/sim/kinematic_drive.h"
#include "rover_server/sim/sim_arm.h"
#include "rover_server/sim/sim_drive.h"
#include "tests/support/flat_arm_yard.h"

namespace rover::testing {

// The tray as the routines see it, noting what the simulator says the pad touched at each
// touch-down (the tray forgets it when it swings back up).
class RecordingTray : public InstrumentTrayInterface {
 public:
  explicit RecordingTray(SimInstrumentTray* tray) : tray_(tray) {}
  StatusOr<bool> MoveTo(double angle_rad) override {
    StatusOr<bool> r = tray_->MoveTo(angle_rad);
    if (r.ok() && *r) touched.push_back(tray_->ContactId().value_or(0));
    return r;
  }
  double AngleRad() const override { return tray_->AngleRad(); }
  std::vector<std::uint32_t> touched;  // ids (0: the ground) at each contact

 private:
  SimInstrumentTray* tray_;
};

struct ArmYard {
  explicit ArmYard(std::unique_ptr<SimWorld> w, proto::ManipulationOptions options = DefaultManipulationOptions(),
                   bool slipping_drive = false, proto::SimArmOptions arm_options = DefaultSimArmOptions())
      : world(std::move(w)) {
    if (slipping_drive) {
      auto d = std::make_unique<SimDrive>(world.get(), &clock, DefaultSimDriveOptions(), Pose2{kRoverX, kRoverY, 0.0});
      truth = d.get();
      drive = std::move(d);
    } else {
      auto d = std::make_unique<KinematicDrive>(&clock, 0.04, DegToRad(2.0), Pose2{kRoverX, kRoverY, 0.0});
      truth = d.get();
      drive = std::move(d);
    }
    arm = std::make_unique<SimArm>(world.get(), &clock, FollowTruePose(world.get(), truth), arm_options);
    tray = std::make_unique<SimInstrumentTray>(world.get(), &clock, FollowTruePose(world.get(), truth), arm_options);
    recording_tray = std::make_unique<RecordingTray>(tray.get());
    EXPECT_TRUE(ValidateManipulationOptions(options).ok()) << ValidateManipulationOptions(options).message();
    ArmDevices devices;
    devices.arm = arm.get();
    devices.strain = arm.get();
    devices.home = arm.get();
    devices.tray = recording_tray.get();
    devices.drive = drive.get();
    devices.clock = &clock;
    controller = std::make_unique<ArmController>(devices, options);
  }

  Eigen::Isometry3d T_world_rover() const { return RoverPoseOnGround(*world, *truth->TruePose()); }
  Eigen::Vector3d ToRover(const Eigen::Vector3d& p_world) const { return T_world_rover().inverse() * p_world; }

  // The point of a rock the navigation cameras see when looking at its centre: where the line of
  // sight from the cameras (front of the body, 0.36 m up) first enters it.
  RoutineTarget SeenTarget(std::uint32_t rock_id) const {
    const RockModel* rock = world->FindRock(rock_id);
    EXPECT_NE(rock, nullptr);
    const Eigen::Vector3d camera = T_world_rover() * Eigen::Vector3d(0.28, 0.0, 0.36);
    const Eigen::Vector3d to = rock->center_m - camera;
    Eigen::Vector3d hit = rock->center_m;
    for (double s = 0.0; s <= 1.0; s += 1e-4) {
      if (rock->Contains(camera + s * to)) {
        hit = camera + s * to;
        break;
      }
    }
    RoutineTarget t;
    t.p_rover_m = ToRover(hit);
    t.sample_id = rock_id;
    return t;
  }

  std::unique_ptr<SimWorld> world;
  SimClock clock;
  std::unique_ptr<DriveInterface> drive;
  GroundTruthInterface* truth = nullptr;
  std::unique_ptr<SimArm> arm;
  std::unique_ptr<SimInstrumentTray> tray;
  std::unique_ptr<RecordingTray> recording_tray;
  std::unique_ptr<ArmController> controller;
};

}  // namespace rover::testing
