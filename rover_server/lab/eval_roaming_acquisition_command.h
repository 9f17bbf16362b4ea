#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab eval roaming-acquisition`: thesis 4.6's run (the cycle in a sample field), graded
// against the simulator's truth, one seed or many (sharded).
void AddEvalRoamingAcquisitionCommand(CLI::App& eval);

}  // namespace rover
