#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab ik`, `rover_lab fk` (MicroArm-I kinematics, appendix A) and `rover_lab eval arm`
// (the sample routines' success rates in the simulated yard).
void AddArmCommands(CLI::App& app);

}  // namespace rover
