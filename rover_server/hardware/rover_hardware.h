#pragma once

#include "rover_server/hardware/arm.h"
#include "rover_server/hardware/clock.h"
#include "rover_server/hardware/drive.h"
#include "rover_server/hardware/fault_injection.h"
#include "rover_server/hardware/ground_truth.h"
#include "rover_server/hardware/sky_camera.h"
#include "rover_server/hardware/stereo_camera.h"

namespace rover {

// The hardware the autonomy drives, as the composition root wired it. Pointers are non-owning;
// any but clock and drive may be null when a backend lacks the device.
struct RoverHardware {
  ClockInterface* clock = nullptr;
  DriveInterface* drive = nullptr;
  StereoCameraInterface* stereo = nullptr;
  ArmInterface* arm = nullptr;
  StrainGaugeInterface* strain = nullptr;
  HomeSensorInterface* home = nullptr;
  InstrumentTrayInterface* tray = nullptr;
  SkyCameraInterface* sky = nullptr;
  GroundTruthInterface* ground_truth = nullptr;
  FaultInjectionInterface* faults = nullptr;  // a simulator's fault injection; null on real hardware
};

}  // namespace rover
