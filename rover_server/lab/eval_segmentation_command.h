#pragma once

namespace CLI {
class App;
}

namespace rover {

// `rover_lab eval segmentation`: thesis table 4.2's categories on rendered pairs of random yards.
void AddEvalSegmentationCommand(CLI::App& eval);

}  // namespace rover
