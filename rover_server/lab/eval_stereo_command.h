#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab eval stereo`: terrain maps of rendered pairs graded against the simulator's truth.
// Adds the subcommand under `eval` (created if absent).
void AddEvalStereoCommand(CLI::App& eval);

}  // namespace rover
