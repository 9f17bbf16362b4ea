#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab stereo`: the terrain-map pipeline on an image pair from files.
void AddStereoCommand(CLI::App& app);

}  // namespace rover
